"""The explorer's web application: a FastAPI app serving the page and a small JSON API.

==========================  ======  ==================================================================
route                       method  answer
==========================  ======  ==================================================================
``/``                       GET     the page (``static/index.html``)
``/static/NAME``            GET     one of the page's files (a fixed list read at start; nothing else)
``/api/models``             GET     the registry: parameters (range, default, scale), options, claims
``/api/frame``              POST    lit spheres of 1–4 models (PNG, shading time, statistics)
``/api/brdf``               POST    lobe in the plane of incidence, θh × θd slice, albedo, op count
``/api/diff``               POST    difference of two models' spheres: heat map, FLIP, ΔE, RMSE
``/api/fit``                POST    fit one model's parameters to another model (503 if unavailable)
``/api/materials``          GET     the fitted MERL materials (503 if unavailable)
``/api/materials/NAME``     GET     one material as a model (``?fit=`` chooses among its fits)
``/api/health``             GET     ``{"status": "ok"}`` and what was warmed up
==========================  ======  ==================================================================

Every answer is JSON except the page's files. Request bodies are validated
(:mod:`shadelab.surfaces.explorer.api`): malformed or out-of-range values get 422 with a message naming
the field, bodies above 64 KiB get 413, a feature whose module is missing gets 503; the body of an
error answer is ``{"detail": "one line"}``. Images come back as ``data:image/png;base64`` URLs.

At start (the app's lifespan) the models the page opens with are rendered once in every view, so the
compiled kernels and caches are ready before the first request.
"""

from __future__ import annotations

import asyncio
import base64
import contextlib
import importlib
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.middleware.trustedhost import TrustedHostMiddleware

from shadelab.errors import ShadelabError
from shadelab.models import REGISTRY
from shadelab.surfaces.explorer import api, views

STATIC_DIR = Path(__file__).parent / "static"
_MEDIA = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
          ".css": "text/css; charset=utf-8", ".png": "image/png", ".svg": "image/svg+xml"}

#: the models the page opens with, the first four registered of this preference list
PREFERRED_DEFAULTS = ("blinn", "phong", "blinn_normalized", "ggx", "cook_torrance", "phong_normalized",
                      "lambert")

_HEADERS = {
    # the page loads only its own files and data: URLs (the images); nothing from elsewhere
    "Content-Security-Policy": "default-src 'self'; img-src 'self' data:; style-src 'self'; "
    "script-src 'self'; connect-src 'self'; frame-ancestors 'none'; base-uri 'none'; form-action 'none'",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
}


def static_files() -> dict[str, Path]:
    """The files ``/static/NAME`` may serve: the regular files directly in ``static/`` with a known
    type. The list is fixed when the app is made, so no request path can reach another file."""
    return {p.name: p for p in sorted(STATIC_DIR.iterdir()) if p.is_file() and p.suffix in _MEDIA}


def default_models() -> list[str]:
    names = [n for n in PREFERRED_DEFAULTS if n in REGISTRY]
    names += [n for n in REGISTRY if n not in names]
    return names[: api.MAX_MODELS]


def _data_url(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def _jsonable(value):
    if isinstance(value, tuple):
        return [float(v) for v in value]
    return float(value)


def describe_registry() -> dict:
    """The registry as the page needs it to build its controls."""
    families = []
    for fam in REGISTRY.values():
        opts = {o.name: o.default for o in fam.options}
        families.append({
            "name": fam.name,
            "category": fam.category,
            "summary": fam.summary,
            "citation": fam.citation,
            "doc": fam.doc,
            "params": [{"name": p.name, "default": _jsonable(p.default), "low": p.low, "high": p.high,
                        "scale": p.scale, "color": p.color, "doc": p.doc} for p in fam.params],
            "options": [{"name": o.name, "choices": list(o.choices), "default": o.default, "doc": o.doc}
                        for o in fam.options],
            "uses": views.param_uses(fam),  # when each parameter changes the BRDF (hides unused sliders)
            "energy_conserving": fam.claims("energy_conserving", opts),
            "reciprocal": fam.claims("reciprocal", opts),
        })
    return {
        "models": families,
        "defaults": default_models(),
        "limits": {"models": api.MAX_MODELS, "lights": api.MAX_LIGHTS, "size": [api.MIN_SIZE, api.MAX_SIZE],
                   "slice": api.MAX_SLICE, "subdivisions": api.MAX_SUBDIVISIONS},
        "features": {"fit": _optional("shadelab.analysis.fitting") is not None,
                     "materials": _optional("shadelab.models.library") is not None},
    }


def _optional(module: str):
    """A module that may not be installed yet (fitting, materials): the module or None."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name and module.startswith(exc.name):
            return None
        raise


# --- the work behind each route ------------------------------------------------------------------


#: overlaps one model's tone mapping and PNG encoding with the next one's shading in multi-model frames
_FRAME_POOL = ThreadPoolExecutor(max_workers=2, thread_name_prefix="explorer-frame")


class KernelGate:
    """Bounds the kernels a long-running explorer compiles.

    Every new model variant (family, options, grey/RGB parameters) needs its own compiled kernel: 3–6 s
    of CPU and ≈ 5 MB that Numba never frees. A request for a variant whose kernel is not ready is
    answered at once with the NumPy reference (:func:`shadelab.shade` ``backend="numpy"``: the same
    values to 1e-12), while the kernel compiles in a worker process (one compilation at a time, started
    and awaited by a background thread; Numba holds the GIL while it compiles, and the requests answered
    meanwhile waited for it when it compiled in this process: a cold model change's answers, median
    335 → 79 ms, max 1695 → 160 ms in alternation, 2026-12-22), which this process then loads from the
    disk cache; later requests use it. At most ``limit`` kernels are compiled per process; past that, new
    variants stay on the NumPy path. So no request waits for a compilation, and CPU and memory stay
    bounded."""

    def __init__(self, limit: int = api.MAX_KERNELS):
        self.limit = limit
        self.ready: set[str] = set()
        self.pending: set[str] = set()
        self.failed: set[str] = set()
        self._lock = threading.Lock()
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="explorer-compile")
        self._compiling = None  # the worker process compiling now (shadelab.kernels.Compiling)

    @staticmethod
    def key(model) -> str:
        from shadelab.kernels import _grey
        from shadelab.kernels._codegen import _module_name

        return _module_name(model.family, model.options, _grey(model))

    def backend(self, model, lights, *, wait: bool = False) -> str:
        """``"auto"`` if ``model``'s kernel is ready, else ``"numpy"`` (and its compilation queued, if the
        cap allows). ``wait=True`` (warm-up) compiles in the calling thread instead."""
        if getattr(model, "family", None) is None:
            return "numpy"  # a measured material: shade() has no kernel for it
        k = self.key(model)
        with self._lock:
            if k in self.ready:
                return "auto"
            if k in self.pending or k in self.failed or len(self.ready) + len(self.pending) >= self.limit:
                return "numpy"
            self.pending.add(k)
        if wait:
            self._compile(k, model, lights)
            return "auto" if k in self.ready else "numpy"
        self._pool.submit(self._compile, k, model, lights)
        return "numpy"

    def _compile(self, k, model, lights) -> None:
        from shadelab.kernels import precompile_start

        ok = stopped = False
        try:
            # the frames' precision (float64 rasters) and lights; a worker that fails costs only time: the
            # render below then compiles here
            compiling = precompile_start([model], np.float64, lights=len(lights), workers=1, background=True)
            with self._lock:
                self._compiling = compiling
            compiling.wait()
            stopped = compiling.stopped
            if not stopped:  # else the server is shutting down (close)
                views.render_sphere(model, lights, size=api.MIN_SIZE, backend="kernel")
                ok = True
        except Exception:  # noqa: BLE001 - a kernel that does not compile: this variant stays on NumPy
            ok = False
        finally:
            with self._lock:
                self._compiling = None
                self.pending.discard(k)
                if ok:
                    self.ready.add(k)
                elif not stopped:
                    self.failed.add(k)

    def stats(self) -> dict:
        with self._lock:
            return {"ready": len(self.ready), "compiling": len(self.pending), "limit": self.limit}

    def close(self) -> None:
        """Stop the worker process compiling now (the server is shutting down): its kernel is not loaded,
        and a later request for it queues it again."""
        with self._lock:
            compiling = self._compiling
        if compiling is not None:
            compiling.close()


KERNELS = KernelGate()


def frame(req: api.FrameRequest, *, wait: bool = False) -> dict:
    lights = req.build_lights()
    models = [m.build(f"models[{i}]") for i, m in enumerate(req.models)]

    def one(model):
        t0 = time.perf_counter()
        backend = KERNELS.backend(model, lights, wait=wait)
        fr = views.render_sphere(model, lights, size=req.size, shading=req.shading,
                                 subdivisions=req.subdivisions, ambient=req.ambient, backend=backend)
        png = views.sphere_png(fr, exposure=req.exposure, tonemap=req.tonemap)
        return {"model": repr(model), "image": _data_url(png), "size": req.size,
                "backend": "kernel" if backend == "auto" else "numpy",
                "shade_ms": fr.shade_ms, "frame_ms": (time.perf_counter() - t0) * 1e3,
                "stats": views.frame_stats(fr)}

    frames = list(_FRAME_POOL.map(one, models)) if len(models) > 1 else [one(models[0])]
    return {"frames": frames}


def brdf(req: api.BrdfRequest) -> dict:
    model = req.model.build("model")
    info = views.analysis(model, slice_size=req.slice_size, albedo_angles=req.albedo_angles)
    sl = info["slice"]
    return {
        "model": repr(model),
        "lobe": views.lobe(model, req.theta_i, samples=req.lobe_samples, cosine=req.cosine),
        "slice": {"image": _data_url(sl["image"]), "log10_min": sl["log10_min"], "log10_max": sl["log10_max"],
                  "phi_d": sl["phi_d"]},
        "albedo": info["albedo"],
        "ops": info["ops"],
        "energy_conserving": model.claims("energy_conserving"),
    }


def diff(req: api.DiffRequest, *, wait: bool = False) -> dict:
    lights = req.build_lights()
    a, b = req.a.build("a"), req.b.build("b")
    kw = {"size": req.size, "shading": req.shading, "subdivisions": req.subdivisions, "ambient": req.ambient}
    fa = views.render_sphere(a, lights, backend=KERNELS.backend(a, lights, wait=wait), **kw)
    fb = views.render_sphere(b, lights, backend=KERNELS.backend(b, lights, wait=wait), **kw)
    # compare what the page shows: the exposed, tone-mapped frames (still linear, before sRGB)
    from shadelab.render.tonemap import tonemap

    da = views.SphereFrame(tonemap(fa.values, req.tonemap, req.exposure), fa.mask, fa.shade_ms)
    db = views.SphereFrame(tonemap(fb.values, req.tonemap, req.exposure), fb.mask, fb.shade_ms)
    d = views.difference(da, db, metric=req.metric)
    return {"image": _data_url(d["image"]), "metrics": d["metrics"], "metric": d["metric"], "vmax": d["vmax"],
            "shade_ms": {"a": fa.shade_ms, "b": fb.shade_ms},
            "ops": {"a": views.cost(a), "b": views.cost(b)}}


def _spec(model) -> dict:
    """A model as the page's model spec: name, options, parameters (RGB as lists)."""
    return {"name": model.name, "options": dict(model.options),
            "params": {k: (list(v) if isinstance(v, tuple) else v) for k, v in model.params().items()}}


def fit_now(req: api.FitRequest) -> dict:
    """The fit itself, in the calling process (the worker process runs this)."""
    fitting = _optional("shadelab.analysis.fitting")
    if fitting is None:
        raise api.ApiError("fitting not available: this installation has no shadelab.analysis.fitting", 503)
    model = req.model.build("model")
    target = req.target.build("target")
    t0 = time.perf_counter()
    before = fitting.model_residual(model, target, loss=req.loss)
    result = fitting.fit_model(model, target, loss=req.loss, starts=req.starts, max_nfev=api.MAX_FIT_NFEV)
    fitted = result.model
    if "ka" in fitted.family.param_names:
        # like with like: the ambient term is not part of the BRDF fit, so B takes A's ambient coefficient
        ka = np.broadcast_to(np.asarray(getattr(target, "ka", 0.0), dtype=float), (3,))
        fitted = fitted.replace(ka=tuple(float(v) for v in np.clip(ka, 0.0, fitted.family.param("ka").high)))
    return {**_spec(fitted), "loss": result.loss, "residual": float(result.residual),
            "residual_before": float(before), "nfev": int(result.nfev),
            "seconds": time.perf_counter() - t0}


def _fit_worker_main(conn) -> None:
    """The fit worker process: answers ``(body dict)`` messages with ``("ok", result)`` or
    ``("error", status, message)``, until the pipe closes."""
    import warnings

    warnings.simplefilter("ignore", RuntimeWarning)
    conn.send(("ready",))
    while True:
        try:
            body = conn.recv()
        except (EOFError, OSError):
            return
        try:
            with np.errstate(all="ignore"):
                conn.send(("ok", fit_now(api.FitRequest.model_validate(body))))
        except api.ApiError as exc:
            conn.send(("error", exc.status, str(exc)))
        except ShadelabError as exc:
            conn.send(("error", 422, str(exc)))
        except Exception as exc:  # noqa: BLE001 - reported as one line, the worker keeps serving
            conn.send(("error", 500, f"fit failed: {type(exc).__name__}: {exc}"[:300]))


class FitWorker:
    """Runs fits in a separate process, one at a time, so that a fit can be stopped.

    A fit past ``limit`` seconds is cancelled by killing the worker (a new one starts with the next
    fit) and the request gets 422 with the reason. A request that waits longer than ``limit`` for a
    running fit gets 429. The worker is also replaced when its memory passes ``max_rss`` bytes (each
    new model variant compiles a kernel there)."""

    def __init__(self, limit: float = api.MAX_FIT_SECONDS, max_rss: int = 1 << 30):
        self.limit = limit
        self.max_rss = max_rss
        self._lock = threading.Lock()
        self._proc = None
        self._conn = None

    def _start(self) -> None:
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")  # not fork: the server has threads
        parent, child = ctx.Pipe()
        proc = ctx.Process(target=_fit_worker_main, args=(child,), name="shadelab-fit", daemon=True)
        proc.start()
        child.close()
        if not parent.poll(120) or parent.recv() != ("ready",):
            proc.kill()
            raise api.ApiError("fit worker did not start", 503)
        self._proc, self._conn = proc, parent

    def stop(self) -> None:
        if self._proc is not None:
            self._proc.kill()
            self._proc.join(5)
            self._conn.close()
        self._proc = self._conn = None

    def _rss(self) -> int:
        try:
            with open(f"/proc/{self._proc.pid}/status", encoding="ascii") as fh:
                for line in fh:
                    if line.startswith("VmRSS:"):
                        return int(line.split()[1]) * 1024
        except (OSError, ValueError, AttributeError):
            pass
        return 0

    def run(self, body: dict) -> dict:
        if not self._lock.acquire(timeout=self.limit):
            raise api.ApiError(f"another fit is running (a fit may take up to {self.limit:g} s); try again", 429)
        try:
            if self._proc is None or not self._proc.is_alive():
                self._start()
            self._conn.send(body)
            if not self._conn.poll(self.limit):
                self.stop()
                raise api.ApiError(f"fit stopped after {self.limit:g} s, the limit per request; use fewer starts "
                                   "or a model with fewer parameters")
            reply = self._conn.recv()
            if self._rss() > self.max_rss:
                self.stop()
            if reply[0] == "ok":
                return reply[1]
            raise api.ApiError(reply[2], reply[1])
        except (EOFError, OSError, BrokenPipeError):
            self.stop()
            raise api.ApiError("fit worker stopped unexpectedly; try again", 503) from None
        finally:
            self._lock.release()


FITS = FitWorker()


def fit(req: api.FitRequest) -> dict:
    """A fit with a wall-clock limit (:class:`FitWorker`); the models are checked here first, so a bad
    request gets its 422 without reaching the worker."""
    if _optional("shadelab.analysis.fitting") is None:
        raise api.ApiError("fitting not available: this installation has no shadelab.analysis.fitting", 503)
    req.model.build("model")
    req.target.build("target")
    return FITS.run(req.model_dump())


def _materials_module():
    mod = _optional("shadelab.models.library")
    if mod is None:
        raise api.ApiError("material library not available: this installation has no "
                           "shadelab.models.library", 503)
    return mod


def materials() -> dict:
    mod = _materials_module()
    return {"materials": [str(m) for m in mod.list_materials()], "fit_order": list(mod.DEFAULT_FIT_ORDER)}


def material(name: str, fit_name: str | None) -> dict:
    """One library material as a model spec the page can load. Published values outside a slider's
    range are clipped into it, and ``clipped`` lists the published values (the page says so)."""
    mod = _materials_module()
    if len(name) > 128 or (fit_name is not None and len(fit_name) > 128):
        raise api.ApiError("material and fit names are at most 128 characters")
    try:
        fits = mod.material_fits(name)
        model = mod.get_material(name, fit_name or None)
    except ShadelabError as exc:
        raise api.ApiError(str(exc), 404) from None
    spec = _spec(model)
    clipped = {}
    for p in model.family.params:
        v = spec["params"][p.name]
        arr = np.asarray(v, dtype=float)
        if np.any(arr < p.low) or np.any(arr > p.high):
            clipped[p.name] = v
            c = np.clip(arr, p.low, p.high)
            spec["params"][p.name] = float(c) if c.ndim == 0 else [float(x) for x in c]
    return {**spec, "material": name, "fit": getattr(model, "fit", fit_name),
            "fits": [k for k, f in fits.items() if f.available], "clipped": clipped}


# --- warm-up -------------------------------------------------------------------------------------


def warm_up(names=None, size: int = 256) -> dict:
    """Render each model once in every view (compiles kernels, fills the rasters and caches). The
    kernels the disk cache lacks compile first on every core (:func:`shadelab.kernels.precompile`): on a
    cold cache the server starts in 5.4 s so, in 6.7 s with the gate's one worker process a model, 5.2 s
    when the gate compiled in a thread (2026-12-22)."""
    from shadelab.kernels import precompile

    t0 = time.perf_counter()
    names = list(names or default_models())
    scene = {"lights": [{"direction": [0.5, 0.5, 0.7]}], "size": size}
    specs = [{"name": n} for n in names]
    models = [api.ModelSpec.model_validate(spec).build("warm-up") for spec in specs]
    precompile([m for m in models if getattr(m, "family", None) is not None], np.float64, lights=1)
    frame(api.FrameRequest.model_validate({**scene, "models": specs}), wait=True)
    frame(api.FrameRequest.model_validate({**scene, "models": specs, "shading": "vertex"}), wait=True)
    for n in names:
        brdf(api.BrdfRequest.model_validate({"model": {"name": n}}))
    if len(names) >= 2:
        diff(api.DiffRequest.model_validate({**scene, "size": 64, "a": specs[0], "b": specs[1]}), wait=True)
    return {"models": names, "seconds": time.perf_counter() - t0}


# --- the app -------------------------------------------------------------------------------------


class BodyLimit:
    """ASGI middleware: refuse request bodies over ``limit`` bytes with 413, before any parsing."""

    def __init__(self, app, limit: int = api.MAX_BODY_BYTES):
        self.app = app
        self.limit = limit

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        for key, value in scope.get("headers", ()):
            if key == b"content-length":
                try:
                    too_big = int(value) > self.limit
                except ValueError:
                    return await _plain_error(send, 400, "malformed Content-Length header")
                if too_big:
                    return await _plain_error(send, 413, f"request body larger than {self.limit} bytes")
        chunks, total, more = [], 0, True
        deadline = asyncio.get_running_loop().time() + api.BODY_SECONDS
        while more:
            try:
                message = await asyncio.wait_for(receive(), max(0.0, deadline - asyncio.get_running_loop().time()))
            except TimeoutError:
                return await _plain_error(send, 408, f"request body not received within {api.BODY_SECONDS:g} s")
            if message["type"] != "http.request":
                return  # client went away
            body = message.get("body", b"")
            total += len(body)
            if total > self.limit:
                return await _plain_error(send, 413, f"request body larger than {self.limit} bytes")
            chunks.append(body)
            more = message.get("more_body", False)
        data = b"".join(chunks)
        sent = False

        async def replay():
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": data, "more_body": False}
            return await receive()

        return await self.app(scope, replay, send)


async def _plain_error(send, status: int, message: str):
    import json

    body = json.dumps({"detail": message}).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})


def warm_rest(stop: threading.Event) -> None:
    """Compile the kernels of every other registered model (default parameters), one at a time, so a
    model picked later on the page is fast too. Runs in a background thread; errors are ignored here
    (the same request made by the page reports them)."""
    done = set(default_models())
    for name in REGISTRY:
        if stop.is_set():
            return
        if name in done:
            continue
        with contextlib.suppress(Exception):
            frame(api.FrameRequest.model_validate({"models": [{"name": name}], "size": 32}), wait=True)
            brdf(api.BrdfRequest.model_validate({"model": {"name": name}, "slice_size": 16, "albedo_angles": 2}))


def create_app(*, warmup: bool = True, warm_all: bool = False, allowed_hosts=None) -> FastAPI:
    """The explorer app.

    ``warmup``: before serving, render the models the page opens with once in every view
    (:func:`warm_up`). ``warm_all``: then compile every other registered model in a background thread
    (:func:`warm_rest`). ``allowed_hosts``: if given, requests whose ``Host`` header names another host
    get 400 — on a loopback server this stops web pages that rebind their own domain name to 127.0.0.1
    from using it (DNS rebinding).
    """

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI):
        app.state.warmup = warm_up() if warmup else {"models": [], "seconds": 0.0}
        stop = threading.Event()
        if warm_all:
            threading.Thread(target=warm_rest, args=(stop,), name="explorer-warm-up", daemon=True).start()
        yield
        stop.set()
        FITS.stop()
        KERNELS.close()

    app = FastAPI(title="shadelab explorer", lifespan=lifespan, docs_url=None, redoc_url=None, openapi_url=None)
    app.state.warmup = {"models": [], "seconds": 0.0}
    files = static_files()

    @app.middleware("http")
    async def headers(request: Request, call_next):
        response = await call_next(request)
        for k, v in _HEADERS.items():
            response.headers.setdefault(k, v)
        if request.url.path.startswith("/api/"):
            response.headers["Cache-Control"] = "no-store"
        return response

    @app.exception_handler(RequestValidationError)
    async def invalid(_request: Request, exc: RequestValidationError):
        return JSONResponse({"detail": api.describe_errors(exc.errors())}, status_code=422)

    @app.exception_handler(api.ApiError)
    async def refused(_request: Request, exc: api.ApiError):
        return JSONResponse({"detail": str(exc)}, status_code=exc.status)

    @app.exception_handler(ShadelabError)
    async def user_error(_request: Request, exc: ShadelabError):
        return JSONResponse({"detail": str(exc)}, status_code=422)

    @app.exception_handler(StarletteHTTPException)
    async def http_error(_request: Request, exc: StarletteHTTPException):
        detail = exc.detail if isinstance(exc.detail, str) else "error"
        return JSONResponse({"detail": detail}, status_code=exc.status_code, headers=exc.headers)

    def page_file(name: str) -> FileResponse:
        path = files.get(name)
        if path is None:
            raise StarletteHTTPException(404, f"no such file: {name[:80]!r}")
        return FileResponse(path, media_type=_MEDIA[path.suffix], headers={"Cache-Control": "no-cache"})

    @app.get("/", include_in_schema=False)
    def index():
        return page_file("index.html")

    @app.get("/static/{name}", include_in_schema=False)
    def static(name: str):
        return page_file(name)

    @app.get("/api/health")
    def health():
        return {"status": "ok", "warmup": app.state.warmup, "kernels": KERNELS.stats()}

    @app.get("/api/models")
    def models():
        return describe_registry()

    @app.post("/api/frame")
    def post_frame(req: api.FrameRequest):
        return frame(req)

    @app.post("/api/brdf")
    def post_brdf(req: api.BrdfRequest):
        return brdf(req)

    @app.post("/api/diff")
    def post_diff(req: api.DiffRequest):
        return diff(req)

    @app.post("/api/fit")
    def post_fit(req: api.FitRequest):
        return fit(req)

    @app.get("/api/materials")
    def get_materials():
        return materials()

    @app.get("/api/materials/{name}")
    def get_material(name: str, fit: str | None = None):
        return material(name, fit)

    app.add_middleware(BodyLimit)
    if allowed_hosts is not None:
        app.add_middleware(TrustedHostMiddleware, allowed_hosts=list(allowed_hosts))
    return app


__all__ = ["create_app", "default_models", "describe_registry", "warm_up"]
