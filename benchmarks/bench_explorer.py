"""Explorer benchmarks: frame time of the lit spheres and a bounded load test of the HTTP server.

1. **Frame time**: the four models the page opens with, each a 256×256 sphere lit by one light
   (validation, shading, tone map, PNG encoding — everything ``POST /api/frame`` does but HTTP),
   with the compiled kernels (``shade(backend="auto")``) against the NumPy reference
   (``backend="numpy"``) in the same process; per-pixel and per-vertex shading. The target is at most
   50 ms for the four spheres on 2 cores.
2. **Load test**: the server in its own process on a free loopback port, 8 concurrent clients
   (threads, one ``httpx.Client`` each) sending 2,000 requests in the mix a light drag produces on the
   page (per step: 4 frames, 4 BRDF views, 1 difference view; the light moves every step). Every
   answer must be 200 (zero errors); latency percentiles p50/p95/p99 overall and per route.
3. **Over HTTP**: on that server, one client, the four spheres of the page per ``POST /api/frame``, the
   time of each answer end to end (the target: at most 50 ms).
4. **Model change**: on the same server, before the load test, each registered model the page does not
   open with (its kernel not compiled: the cold case) — one 256² frame and one BRDF view, sent together
   as the page does; the time until both answered. The target is at most 1 s.

Both run pinned to at most 2 CPU cores. Results are printed and written to their section of
``docs/benchmarks.md`` (``benchmarks/sections.py``; ``--no-write`` to skip)::

    .venv/bin/python benchmarks/bench_explorer.py [--requests 2000] [--clients 8] [--no-write]
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import os
import platform
import statistics
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as `python benchmarks/bench_explorer.py`
    sys.path.insert(0, str(ROOT))
CORES = 2


def pin_cores():
    """Run on at most CORES cores (and tell Numba so)."""
    os.environ.setdefault("NUMBA_NUM_THREADS", str(CORES))
    if hasattr(os, "sched_setaffinity"):
        cpus = sorted(os.sched_getaffinity(0))[:CORES]
        os.sched_setaffinity(0, cpus)
        return cpus
    return None


def pct(values, q):
    return float(np.percentile(np.asarray(values, dtype=float), q))


def light(i: int) -> list:
    a = 0.37 * i
    return [{"direction": [0.6 * np.cos(a), 0.6 * np.sin(a), 0.55], "intensity": 1.0}]


# --- 1. frame time -------------------------------------------------------------------------------


@contextlib.contextmanager
def backend_of(views, backend: str):
    """Make the explorer's sphere renderer call ``shade`` with ``backend``, whatever backend its caller
    passes (the server passes its kernel gate's: a ``functools.partial`` default would lose to it, and the
    NumPy column measured the kernels)."""
    original = views.render_sphere

    def render(*args, **kwargs):
        return original(*args, **{**kwargs, "backend": backend})

    views.render_sphere = render
    try:
        yield
    finally:
        views.render_sphere = original


def bench_frames(reps: int = 40) -> dict:
    from shadelab.surfaces.explorer import api, server, views

    names = server.default_models()
    specs = [{"name": n} for n in names]

    def one(i, backend, shading, wait=False):
        # server.frame with the shading backend chosen: the same work as POST /api/frame but HTTP
        req = api.FrameRequest.model_validate({"models": specs, "size": 256, "lights": light(i), "shading": shading})
        t0 = time.perf_counter()
        with backend_of(views, backend):
            frames = server.frame(req, wait=wait)["frames"]
        ms = (time.perf_counter() - t0) * 1e3
        if backend == "auto" and shading == "pixel" and any(f["backend"] != "kernel" for f in frames):
            raise SystemExit("the compiled column's frames were shaded by NumPy: a kernel is not ready")
        return ms, [f["shade_ms"] for f in frames]

    configs = [(shading, backend) for shading in ("pixel", "vertex") for backend in ("auto", "numpy")]
    for shading, backend in configs:
        for i in range(3):  # warm-up: compile the kernels (waiting, as the server warms up), fill rasters
            one(i, backend, shading, wait=True)
    # the configurations take turns, so that the load of a shared machine affects them alike
    times = {c: ([], []) for c in configs}
    for i in range(reps):
        for shading, backend in configs:
            t, s = one(i + 3, backend, shading)
            times[shading, backend][0].append(t)
            times[shading, backend][1].append(s)
    out = {"models": names}
    for (shading, backend), (totals, shades) in times.items():
        key = f"{shading}/{'kernel' if backend == 'auto' else 'numpy'}"
        out[key] = {
            "median": statistics.median(totals), "p95": pct(totals, 95), "min": min(totals),
            "shade_median": [statistics.median(s[k] for s in shades) for k in range(len(names))],
        }
    return out


# --- 2. load test --------------------------------------------------------------------------------


def start_server() -> tuple[subprocess.Popen, str]:
    code = (
        "import sys\n"
        "from shadelab.surfaces.commands.explore import bind, make_server, address\n"
        "sock = bind('127.0.0.1', 0)\n"
        "srv = make_server(sock)\n"
        "print(address(sock), flush=True)\n"
        "srv.run(sockets=[sock])\n"
    )
    env = {**os.environ, "NUMBA_NUM_THREADS": str(CORES)}
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, env=env)
    url = proc.stdout.readline().strip()
    if not url.startswith("http://127.0.0.1:"):
        proc.kill()
        raise SystemExit(f"the explorer server did not start (got {url!r})")
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            if httpx.get(url + "api/health", timeout=5).status_code == 200:
                return proc, url
        except httpx.HTTPError:
            time.sleep(0.2)
    proc.kill()
    raise SystemExit("the explorer server did not answer within 120 s")


def plan(n: int, names: list) -> list:
    """The requests of n/9 light-drag steps: 4 frames, 4 BRDF views, 1 difference view per step."""
    reqs = []
    step = 0
    while len(reqs) < n:
        lights = light(step)
        theta = float(np.degrees(np.arccos(lights[0]["direction"][2] / np.linalg.norm(lights[0]["direction"]))))
        for name in names:
            reqs.append(("frame", "/api/frame", {"models": [{"name": name}], "size": 256, "lights": lights}))
        for name in names:
            reqs.append(("brdf", "/api/brdf", {"model": {"name": name}, "theta_i": round(theta, 3)}))
        reqs.append(("diff", "/api/diff", {"a": {"name": names[0]}, "b": {"name": names[1]}, "size": 256,
                                           "lights": lights}))
        step += 1
    return reqs[:n]


def load_test(url: str, n: int, clients: int, names: list) -> dict:
    reqs = plan(n, names)
    lock = threading.Lock()
    next_i = [0]
    results = []  # (kind, seconds, status or error)

    def worker():
        with httpx.Client(base_url=url, timeout=60) as c:
            while True:
                with lock:
                    i = next_i[0]
                    next_i[0] += 1
                if i >= len(reqs):
                    return
                kind, path, body = reqs[i]
                t0 = time.perf_counter()
                try:
                    r = c.post(path, json=body)
                    ok = r.status_code if r.status_code != 200 or r.json() else "empty"
                except Exception as exc:  # noqa: BLE001 - every failure is counted, none may happen
                    ok = type(exc).__name__
                results.append((kind, time.perf_counter() - t0, ok))

    t0 = time.perf_counter()
    threads = [threading.Thread(target=worker) for _ in range(clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.perf_counter() - t0
    errors = [r for r in results if r[2] != 200]

    def summary(rows):
        ms = [r[1] * 1e3 for r in rows]
        return {"n": len(ms), "p50": pct(ms, 50), "p95": pct(ms, 95), "p99": pct(ms, 99), "max": max(ms)}

    out = {"requests": len(results), "clients": clients, "wall_s": wall, "rps": len(results) / wall,
           "errors": len(errors), "error_kinds": sorted({str(e[2]) for e in errors}), "all": summary(results)}
    for kind in ("frame", "brdf", "diff"):
        out[kind] = summary([r for r in results if r[0] == kind])
    return out


def http_frames(url: str, names: list, reps: int = 40) -> dict:
    """``POST /api/frame`` with the page's spheres (256², the light moving), one client, over HTTP: each
    answer's time end to end, after three of warm-up; every frame must be 200 and shaded by a kernel."""
    def body(i):
        return {"models": [{"name": n} for n in names], "size": 256, "lights": light(i)}

    ms = []
    with httpx.Client(base_url=url, timeout=60) as c:
        for i in range(3):
            c.post("/api/frame", json=body(i))
        for i in range(reps):
            t0 = time.perf_counter()
            r = c.post("/api/frame", json=body(i + 3))
            ms.append((time.perf_counter() - t0) * 1e3)
            if r.status_code != 200 or any(f["backend"] != "kernel" for f in r.json()["frames"]):
                raise SystemExit(f"POST /api/frame: {r.status_code}, or a sphere not shaded by its kernel")
    return {"n": reps, "p50": pct(ms, 50), "p95": pct(ms, 95), "max": max(ms)}


def model_changes(url: str, names: list) -> dict:
    """Time to the answers of a model change (frame + BRDF view in parallel) for each model in ``names``."""
    out = {}
    with httpx.Client(base_url=url, timeout=60) as c, ThreadPoolExecutor(2) as pool:
        for name in names:
            t0 = time.perf_counter()
            f = pool.submit(c.post, "/api/frame", json={"models": [{"name": name}], "size": 256})
            b = pool.submit(c.post, "/api/brdf", json={"model": {"name": name}})
            rf, rb = f.result(), b.result()
            ms = (time.perf_counter() - t0) * 1e3
            if rf.status_code == rb.status_code == 200:
                out[name] = (ms, rf.json()["frames"][0]["backend"])
    return out


# --- report --------------------------------------------------------------------------------------


def machine() -> str:
    import numba

    from shadelab.machine import cpu_model

    cpu = cpu_model()

    load = f"; load average {os.getloadavg()[0]:.1f} from other processes at the start" if hasattr(
        os, "getloadavg") else ""
    return (f"{cpu}, pinned to {CORES} cores; Python {platform.python_version()}, NumPy {np.__version__}, "
            f"Numba {numba.__version__}{load}")


def report(frames: dict, load: dict, changes: dict, where: str, http: dict | None = None) -> str:
    names = ", ".join(f"`{n}`" for n in frames["models"])
    k, npy = frames["pixel/kernel"], frames["pixel/numpy"]
    vk, vn = frames["vertex/kernel"], frames["vertex/numpy"]
    lines = [
        "## 6. Explorer: frame time and load test",
        "",
        f"Measured by `benchmarks/bench_explorer.py` on {datetime.date.today().isoformat()}: {where}.",
        "",
        f"**Frame time** — four 256×256 spheres ({names}), one light, everything `POST /api/frame` does "
        "except HTTP (validation, shading, tone map, PNG). Median of 40 frames with the light moving, "
        "after warm-up, the four configurations taking turns. Per-vertex shading evaluates the model at "
        "162 vertices only, where `shade` uses NumPy in both columns (below its kernel threshold):",
        "",
        "| shading | compiled kernels: median (p95) | NumPy reference: median (p95) | ratio |",
        "|---|---|---|---|",
        f"| per pixel | {k['median']:.1f} ms ({k['p95']:.1f}) | {npy['median']:.1f} ms ({npy['p95']:.1f}) "
        f"| {npy['median'] / k['median']:.2f}× |",
        f"| per vertex (162-vertex icosphere) | {vk['median']:.1f} ms ({vk['p95']:.1f}) "
        f"| {vn['median']:.1f} ms ({vn['p95']:.1f}) | {vn['median'] / vk['median']:.2f}× |",
        "",
        "Shading alone (the `shade` call, per model, median): "
        + ", ".join(f"`{n}` {t:.2f} ms" for n, t in zip(frames["models"], k["shade_median"], strict=True))
        + f". Target: ≤ 50 ms for the four spheres — **{'met' if k['median'] <= 50 else 'not met'}**.",
        "",
        f"**Load test** — the server in its own process on loopback, {load['clients']} concurrent clients, "
        f"{load['requests']} requests in the mix of a light drag (per step 4 frames at 256², 4 BRDF views, "
        f"1 difference view with FLIP/ΔE/RMSE at 256²): **{load['errors']} errors**, "
        f"{load['rps']:.1f} requests/s, {load['wall_s']:.1f} s in all.",
        "",
        "| route | requests | p50 | p95 | p99 | max |",
        "|---|---|---|---|---|---|",
    ]
    for kind, label in (("all", "all"), ("frame", "`/api/frame` (1 model)"), ("brdf", "`/api/brdf`"),
                        ("diff", "`/api/diff`")):
        s = load[kind]
        lines.append(f"| {label} | {s['n']} | {s['p50']:.1f} ms | {s['p95']:.1f} ms | {s['p99']:.1f} ms "
                     f"| {s['max']:.1f} ms |")
    lines += ["", "Latencies include queueing: 8 clients share 2 cores, so a request waits for the ones "
              "ahead of it. The page itself keeps at most one request in flight per view.", ""]
    if http:
        lines += [f"**Over HTTP** — one client, `POST /api/frame` with the four spheres (256², the light moving, "
                  f"their PNGs in the answer), {http['n']} requests after 3 of warm-up, the server in its own "
                  f"process: median {http['p50']:.1f} ms, p95 {http['p95']:.1f} ms, max {http['max']:.1f} ms. "
                  f"Target ≤ 50 ms end to end — **{'met' if http['p50'] <= 50 else 'not met'}**.", ""]
    if changes:
        ms = sorted(v[0] for v in changes.values())
        backends = sorted({v[1] for v in changes.values()})
        lines += [f"**Model change** — each of the {len(changes)} registered models the page does not open with, "
                  "cold (kernel not compiled; answered by the "
                  f"{' and '.join(backends)} path{'s' if len(backends) > 1 else ''} while a worker process "
                  "compiles it): one 256² frame and one BRDF view sent together, time until both answered: "
                  f"median {statistics.median(ms):.0f} ms, max {ms[-1]:.0f} ms "
                  f"(slowest: `{max(changes, key=lambda n: changes[n][0])}`). Target ≤ 1 s — "
                  f"**{'met' if ms[-1] <= 1000 else 'not met'}**.", ""]
    return "\n".join(lines)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requests", type=int, default=2000)
    ap.add_argument("--clients", type=int, default=8)
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args(argv)
    if not (1 <= args.requests <= 100_000 and 1 <= args.clients <= 64):
        raise SystemExit("--requests must be in 1..100000 and --clients in 1..64")
    pin_cores()
    where = machine()
    frames = bench_frames()
    print({k: v for k, v in frames.items()})
    proc, url = start_server()
    try:
        from shadelab.models import REGISTRY
        from shadelab.surfaces.explorer import server

        rest = [n for n in REGISTRY if n not in server.default_models()]
        # one client first, on the quiet server: the model changes leave kernels compiling behind them
        http = http_frames(url, server.default_models())
        print(http)
        changes = model_changes(url, rest)
        print(changes)
        load = load_test(url, args.requests, args.clients, server.default_models())
    finally:
        proc.terminate()
        proc.wait(10)
    print(load)
    text = report(frames, load, changes, where, http)
    print(text)
    if not args.no_write:
        from benchmarks import sections
        from shadelab.render.image_io import atomic_path

        out = sections.BENCHMARKS_MD
        old = out.read_text(encoding="utf-8") if out.exists() else "# Benchmarks\n"
        with atomic_path(out) as tmp:
            tmp.write_text(sections.replace(old, "explorer", text), encoding="utf-8")
        print(f"wrote the explorer section of {out.relative_to(ROOT)}")
    if load["errors"]:
        raise SystemExit(f"{load['errors']} requests failed: {load['error_kinds']}")


if __name__ == "__main__":
    main()
