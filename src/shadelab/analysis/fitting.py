"""Fitting a registered model's parameters to a reference BRDF by bounded nonlinear least squares.

The reference is anything with ``fcos(N, L, V)``: another registered model, a tabulated or measured
:class:`~shadelab.analysis.merl.MerlBRDF`, a material of the library. :func:`fit_model` minimises one
of the losses

``"l2_cosine"``
    the cosine-weighted L2 of :mod:`shadelab.analysis.brdf_metrics` (Ngan et al. 2005) on a
    :func:`~shadelab.analysis.brdf_metrics.direction_grid`;
``"l2_log"``
    the log-space L2 on the same grid (weights the tails of narrow lobes);
``"image"``
    the RMSE, over the pixels that show an object, of two renders of a scene in which every material
    is the model and the reference in turn (pixel shading, ambient term excluded: it is not part of
    the BRDF). The scene is ray cast once into a G-buffer (:func:`shadelab.render.gbuffer.raycast`);
    each evaluation only re-shades its covered pixels, so a fit costs a few hundred shadings of the
    hit pixels, not renders;

with :func:`scipy.optimize.least_squares` (trust-region reflective, bounds from each parameter's
``Param.low``/``Param.high``). A parameter with ``Param.scale == "log"`` (exponents, roughness) is
optimised as its logarithm, which makes the problem far better conditioned across decades.

RGB strategy
------------
A parameter declared as a colour (``Param.color``: ``kd``, ``ks``, ``F0`` …) is fitted **per
channel**, every other parameter (exponents, roughness, indices of refraction) is **shared** by the
three channels. The residuals of the three channels are minimised jointly, so the shared shape is the
best one for the three channels together. This keeps the fitted model a single lobe shape with a
colour, as every published fit of the MERL materials is (Ngan et al. 2005), and it needs one fit, not
three. The ambient coefficient ``ka`` is never fitted (it scales the ambient light, not the BRDF),
nor is a parameter declared ``Param.fitted = False`` (He's wavelength, a setting of the light) unless
it is named in ``free``, nor is a parameter that the chosen options leave unused (``ior`` with
``fresnel='schlick'``, ``alpha_x`` of an isotropic model): one probe evaluation per parameter finds them.

Jacobian
--------
``least_squares`` gets the Jacobian by forward differences (SciPy's ``2-point`` step,
``√ε · max(1, |x|)``, turned inwards at an upper bound) computed **by groups of columns**
(Curtis, Powell & Reid 1974): the residual is one row per sample and channel, and the red value of a
per-channel parameter moves only the red rows (a formula sees one colour channel at a time,
docs/formulas.md; a test checks it for every registry model), so ``kd_r``, ``kd_g`` and ``kd_b`` are
stepped together in one evaluation. A model with three colour and two shared parameters needs 5
evaluations per Jacobian instead of 11; the result equals column-by-column differences to rounding
(``tests/test_fitting.py``), and a study fit costs about half the evaluations it did.

Starts
------
Start 0 begins at the model's own values (``x0``, or the family defaults); starts 1, 2 … begin at
points drawn uniformly in the (log-)box of the bounds by ``numpy.random.default_rng(seed)`` — the
same seed gives the same starts. The start with the lowest final loss wins.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from shadelab.analysis.brdf_metrics import (
    DirectionGrid,
    direction_grid,
    residual_l2_cosine,
    residual_l2_log,
)
from shadelab.errors import ShadelabError
from shadelab.models.base import Model
from shadelab.models.registry import get_family, get_model

__all__ = ["FitResult", "FitStart", "LOSSES", "fit_model", "model_residual"]

#: The losses :func:`fit_model` can minimise.
LOSSES = ("l2_cosine", "l2_log", "image")

#: the default sampling of the BRDF-space losses (``fit_model`` and ``shadelab fit``): polar and azimuth
#: midpoints and the largest polar angle in degrees
DEFAULT_GRID = {"n_theta": 16, "n_phi": 16, "theta_max": 80.0}


def default_grid():
    """``direction_grid(**DEFAULT_GRID)``: the one default grid of the fitting API and the CLI."""
    return direction_grid(DEFAULT_GRID["n_theta"], DEFAULT_GRID["n_phi"], theta_max=DEFAULT_GRID["theta_max"])

#: Parameters that are never fitted: they do not enter the BRDF.
_NOT_BRDF = ("ka",)


@dataclass(frozen=True)
class FitStart:
    """One start of a fit: where it began, where it ended and what it cost."""

    index: int
    initial: dict
    params: dict
    loss: float
    nfev: int
    status: int
    message: str


@dataclass(frozen=True)
class FitResult:
    """The outcome of :func:`fit_model`.

    Attributes
    ----------
    model : Model
        The fitted model (options as given, fitted parameters, ``ka`` and fixed ones unchanged).
    params : dict
        The fitted parameter values (float for shared, RGB tuple for per-channel parameters).
    loss : str
        The loss minimised.
    residual : float
        Final value of the loss (the metric itself, e.g. ``l2_cosine`` in sr⁻¹, not its square).
    loss_curve : ndarray
        Loss after each iteration of the winning start (its first entry is the loss at the start).
    nfev : int
        Residual evaluations over all starts (the Jacobian's finite differences included).
    start : int
        Index of the winning start.
    starts : list of FitStart
        Every start, in order.
    """

    model: Model
    params: dict
    loss: str
    residual: float
    loss_curve: np.ndarray
    nfev: int
    start: int
    starts: list = field(default_factory=list)

    def _repr_html_(self):
        from shadelab.surfaces.notebook import fit_html

        return fit_html(self)

    def summary(self) -> str:
        pars = ", ".join(f"{k}={_fmt(v)}" for k, v in self.params.items())
        return (f"{self.model.name}: {pars}; {self.loss} = {self.residual:.6g} after {self.nfev} evaluations "
                f"(start {self.start} of {len(self.starts)})")


def _fmt(v) -> str:
    if isinstance(v, tuple):
        return "(" + ", ".join(f"{x:.6g}" for x in v) + ")"
    return f"{v:.6g}"


# --- samples: where model and reference are compared -----------------------------------------------


class _Samples:
    """Blocks ``(N, L, V, weight)``: a value is ``Σ_blocks weight · fcos(N, L, V)`` per sample."""

    def __init__(self, blocks, scale):
        self.blocks = blocks  # list of (comps (9 arrays (k,1)), weight (k,3) or None, vectors (N, L, V))
        self.scale = scale
        self.backend = "auto"  # "kernel", "numpy", or "auto": the kernel from KERNEL_MIN_PAIRS pairs on
        self.grey = None  # per family parameter: True if its three channels are equal in every evaluation

    @classmethod
    def from_grid(cls, grid: DirectionGrid):
        comps = [np.broadcast_to(grid.N, grid.L.shape)[:, i, None] for i in range(3)]
        comps += [grid.L[:, i, None] for i in range(3)] + [grid.V[:, i, None] for i in range(3)]
        return cls([(comps, None, (np.broadcast_to(grid.N, grid.L.shape), grid.L, grid.V))], None)

    @classmethod
    def from_gbuffer(cls, gbuffer, lights):
        """The covered pixels of a G-buffer (:func:`shadelab.render.gbuffer.raycast`), one block per
        light weighted by its intensity, attenuation and shadow; the residual is the RMSE over the
        covered pixels only (the background agrees exactly and would dilute it)."""
        from shadelab.illumination.shading import light_samples

        m = gbuffer.mask
        if not m.any():
            raise ShadelabError("image loss: the scene's camera sees no object")
        if not lights:
            raise ShadelabError("image loss: the scene has no light")
        P, N, V = gbuffer.points[m], gbuffer.normals[m], gbuffer.view[m]
        vis = None if gbuffer.visibility is None else gbuffer.visibility[m]
        blocks = []
        for j, L, w in light_samples(lights, P):
            if vis is not None:
                w = w * vis[:, j, None]
            comps = [a[:, i, None] for a in (N, L, V) for i in range(3)]
            blocks.append((comps, w, (N, L, V)))
        return cls(blocks, 1.0 / np.sqrt(3.0 * len(P)))

    #: from this many direction pairs on, :meth:`model_values` runs the model's compiled kernel (its
    #: per-channel variant compiles once per machine, ≈ 10 s; below this the NumPy formula is as fast)
    KERNEL_MIN_PAIRS = 4096

    def model_values(self, model: Model, p) -> np.ndarray:
        """``Σ_blocks weight · fcos`` of ``model``'s formula with the parameter list ``p`` (one (3,)
        array per parameter, in the family's order)."""
        kern = self._kernel(model)
        total = None
        for b, (comps, weight, _) in enumerate(self.blocks):
            if kern is not None:
                out = self._compiled(kern, b, p)
            else:
                with np.errstate(all="ignore"):  # np.where evaluates discarded branches too
                    out = model.formula(*comps, p)
                out = np.broadcast_to(out, (len(comps[3]), 3))
            out = out if weight is None else out * weight
            total = out if total is None else total + out
        return total

    def _kernel(self, model: Model):
        """The compiled evaluation kernel of ``model``'s formula, or None: few pairs, or a formula that
        does not compile. Parameters marked in :attr:`grey` (a fit's shared shape parameters) are read
        from channel 0, so that what depends only on them and the geometry (a distribution, He's series)
        is computed once for the three channels (the kernels' grey mask, docs/design.md §10); every
        other parameter is per channel."""
        few = len(self.blocks[0][0][3]) < self.KERNEL_MIN_PAIRS
        if self.backend == "numpy" or (self.backend == "auto" and few):
            return None
        grey = tuple(self.grey) if self.grey is not None else (False,) * len(model.family.params)
        key = (model.family.name, tuple(sorted(model.options.items())), grey)
        cache = self.__dict__.setdefault("_kernels", {})
        if key not in cache:
            try:
                from shadelab.kernels._codegen import kernel_module

                cache[key] = kernel_module(model.family, model.options, grey).eval_fcos  # fcos, N per pair, AoS
            except Exception:  # noqa: BLE001 - any compilation failure: the NumPy formula is the reference
                cache[key] = None
        return cache[key]

    def _compiled(self, kern, b: int, p) -> np.ndarray:
        """One block through the compiled kernel: the same values as the NumPy formula to 1e-12
        (tests/test_kernels.py), without a Model per evaluation."""
        arrays = self.__dict__.setdefault("_flat", {})
        if b not in arrays:
            N, L, V = self.blocks[b][2]
            arrays[b] = tuple(np.ascontiguousarray(np.broadcast_to(a, L.shape), dtype=np.float64).reshape(-1)
                              for a in (N, L, V))
        Nk, Lk, Vk = arrays[b]
        n = Lk.shape[0] // 3
        params = np.ascontiguousarray(np.stack([np.broadcast_to(np.asarray(v, float), (3,)) for v in p], axis=-1))
        out = np.empty((n, 3))
        kern(Nk, Lk, Vk, params, out.reshape(-1), 0, n, False)  # plain stores: the fit reads it next
        return out

    def reference_values(self, reference) -> np.ndarray:
        total = None
        for _, weight, (N, L, V) in self.blocks:
            out = np.asarray(reference.fcos(N, L, V), dtype=float)
            out = np.broadcast_to(out, (len(L), 3)) if out.shape[-1:] == (3,) else np.repeat(out[:, None], 3, 1)
            out = out if weight is None else out * weight
            total = out if total is None else total + out
        if not np.all(np.isfinite(total)):
            raise ShadelabError(f"{getattr(reference, 'name', 'reference')}: non-finite BRDF values")
        return total


def _residual_fn(loss, samples, grid):
    if loss == "l2_cosine":
        return lambda fm, fr: residual_l2_cosine(fm, fr, grid)
    if loss == "l2_log":
        return lambda fm, fr: residual_l2_log(fm, fr, grid)
    return lambda fm, fr: ((fm - fr) * samples.scale).ravel()


# --- parameter vector ------------------------------------------------------------------------------


@dataclass
class _Layout:
    """Which parameters are free, how they map to the optimiser's vector and back."""

    family: object
    base: dict  # name -> (3,) current values of every parameter
    free: list  # (name, per_channel, log)
    lower: np.ndarray
    upper: np.ndarray

    def to_x(self, values: dict) -> np.ndarray:
        x = []
        for name, per_channel, log in self.free:
            v = np.asarray(values[name], float)
            v = v if per_channel else v[:1]
            x.extend(np.log(v) if log else v)
        return np.array(x, dtype=float)

    def to_values(self, x) -> dict:
        values = {k: v.copy() for k, v in self.base.items()}
        i = 0
        for name, per_channel, log in self.free:
            k = 3 if per_channel else 1
            v = np.asarray(x[i:i + k], float)
            v = np.exp(v) if log else v
            values[name] = v if per_channel else np.repeat(v, 3)
            i += k
        return values

    def p_list(self, x):
        values = self.to_values(x)
        return [values[q.name] for q in self.family.params]

    def clip(self, x) -> np.ndarray:
        # strictly inside the box: least_squares needs x0 feasible and trf prefers it interior
        span = self.upper - self.lower
        return np.clip(x, self.lower + 1e-9 * span, self.upper - 1e-9 * span)


def _layout(model: Model, fixed, free) -> _Layout:
    family = model.family
    names = family.param_names
    for k in list(fixed) + list(free or ()):
        if k not in names:
            raise ShadelabError(f"fit: {family.name} has no parameter {k!r}; valid: {', '.join(names)}")
    base = {k: np.array(v, dtype=float) for k, v in model.values.items()}
    for k, v in fixed.items():
        base[k] = family.param(k).coerce(v, family.name)
    chosen = [p for p in family.params
              if p.name not in _NOT_BRDF and p.name not in fixed
              and (p.name in free if free is not None else p.fitted)]
    if not chosen:
        raise ShadelabError(f"fit: {family.name} has no free parameter to fit")
    lay, lo, hi = [], [], []
    for p in chosen:
        log = p.scale == "log"
        low, high = float(p.low), float(p.high)
        if log and low <= 0.0:
            low = high * 1e-6  # log scale needs a positive lower bound
        if log:
            low, high = np.log(low), np.log(high)
        k = 3 if p.color else 1
        lay.append((p.name, p.color, log))
        lo += [low] * k
        hi += [high] * k
    # a log-scaled value of 0 (allowed by some ranges) has no logarithm: start at the lower bound
    for name, _, log in lay:
        if log:
            base[name] = np.maximum(base[name], np.exp(min(lo)))
    return _Layout(family, base, lay, np.array(lo), np.array(hi))


def _drop_unused(layout: _Layout, samples, model) -> _Layout:
    """Leave out parameters that the model's formula does not use under its options (``ior`` with
    ``fresnel='schlick'``, ``alpha_x`` of an isotropic model): changing one changes no sample."""
    x = layout.to_x(layout.base)
    base = samples.model_values(model, layout.p_list(x))
    keep, lo, hi, i = [], [], [], 0
    for entry in layout.free:
        k = 3 if entry[1] else 1
        probe = x.copy()
        span = layout.upper[i:i + k] - layout.lower[i:i + k]
        # a tenth of the range, towards the middle of the box, stays inside the bounds
        mid = 0.5 * (layout.upper[i:i + k] + layout.lower[i:i + k])
        probe[i:i + k] += np.where(probe[i:i + k] < mid, 0.1, -0.1) * span
        if not np.array_equal(samples.model_values(model, layout.p_list(probe)), base):
            keep.append(entry)
            lo.extend(layout.lower[i:i + k])
            hi.extend(layout.upper[i:i + k])
        i += k
    if not keep:
        raise ShadelabError(f"fit: no free parameter of {model.name} changes its BRDF with these options")
    return _Layout(layout.family, layout.base, keep, np.array(lo), np.array(hi))


# --- the fit ---------------------------------------------------------------------------------------


def _as_model(model, options) -> Model:
    if isinstance(model, Model):
        if options:
            return get_model(model.name, **{**model.options, **options}, **model.params())
        return model
    if isinstance(model, str):
        get_family(model)  # a clear error for an unknown name
        return get_model(model, **(options or {}))
    raise ShadelabError(f"fit: expected a model name or a Model, got {model!r}")


def model_residual(model, reference, *, loss: str = "l2_cosine", grid: DirectionGrid | None = None,
                   scene=None, width: int = 64, height: int = 36) -> float:
    """The value of a fitting loss for a model as it stands (no fitting)."""
    grid, samples, resid = _setup(loss, grid, scene, width, height)
    fr = samples.reference_values(reference)
    fm = samples.reference_values(model)
    return float(np.linalg.norm(resid(fm, fr)))


def _setup(loss, grid, scene, width, height):
    if loss not in LOSSES:
        raise ShadelabError(f"fit: unknown loss {loss!r}; choose one of: {', '.join(LOSSES)}")
    if loss == "image":
        if scene is None:
            raise ShadelabError("fit: the image loss needs a scene")
        from shadelab.render.gbuffer import raycast

        samples = _Samples.from_gbuffer(raycast(scene, width=width, height=height, shading="pixel"),
                                        list(scene.lights))
    else:
        grid = grid if grid is not None else default_grid()
        samples = _Samples.from_grid(grid)
    return grid, samples, _residual_fn(loss, samples, grid)


def fit_model(model, reference, *, loss: str = "l2_cosine", grid: DirectionGrid | None = None,
              starts: int = 3, seed: int = 0, fixed: dict | None = None, free=None,
              options: dict | None = None, scene=None, width: int = 64, height: int = 36,
              max_nfev: int | None = 400, tol: float = 1e-10, backend: str = "auto") -> FitResult:
    """Fit ``model``'s parameters to ``reference``.

    Parameters
    ----------
    model : str or Model
        A registry name (start 0 from the family defaults) or a Model (start 0 from its values,
        its options kept).
    reference : BRDF
        Anything with ``fcos(N, L, V)`` (a Model, a MerlBRDF, a library material …).
    loss : {"l2_cosine", "l2_log", "image"}, default "l2_cosine"
        See the module notes.
    grid : DirectionGrid, optional
        For the BRDF-space losses; default :func:`default_grid` (16 × 16 midpoints, θ ≤ 80°, as
        Ngan et al. 2005 limited their fits; the same grid as ``shadelab fit``'s defaults, so the CLI
        and the API give the same answer).
    starts : int, default 3
        Number of starts (≥ 1), see the module notes.
    seed : int, default 0
        Seed of the random starts.
    fixed : dict, optional
        Parameters held at given values (e.g. ``{"kd": 0}`` to fit a specular lobe alone).
    free : sequence of str, optional
        Fit only these parameters (the others keep the model's values).
    options : dict, optional
        Model options (``fresnel=…``, ``power=…``) when ``model`` is a name.
    scene : Scene, optional
        For ``loss="image"``; rendered at ``width × height`` pixels.
    max_nfev : int, default 400
        Evaluation budget per start (``least_squares``'s ``max_nfev``).
    tol : float, default 1e-10
        ``ftol``, ``xtol`` and ``gtol`` of ``least_squares``.
    backend : {"auto", "kernel", "numpy"}, default "auto"
        How the model is evaluated: ``"kernel"`` its compiled per-channel kernel (compiled once per
        machine, ≈ 10 s, then cached on disk; 2–3× faster than NumPy for the expensive models on a
        few thousand pairs), ``"numpy"`` its formula on arrays, ``"auto"`` the kernel from
        ``_Samples.KERNEL_MIN_PAIRS`` pairs on. The study uses ``"kernel"``: it fits each model a
        hundred times.

    Returns
    -------
    FitResult
    """
    model = _as_model(model, options)
    if int(starts) != starts or starts < 1:
        raise ShadelabError(f"fit: starts must be a positive integer, got {starts!r}")
    if not hasattr(reference, "fcos"):
        raise ShadelabError(f"fit: the reference {reference!r} is not a BRDF (no fcos method)")
    if backend not in ("auto", "kernel", "numpy"):
        raise ShadelabError(f"fit: backend must be 'auto', 'kernel' or 'numpy', got {backend!r}")
    grid, samples, resid = _setup(loss, grid, scene, width, height)
    samples.backend = backend
    layout = _layout(model, dict(fixed or {}), free)
    colour = {name for name, per_channel, _ in layout.free if per_channel}
    # grey in every evaluation: a shared fitted parameter, or a held one whose channels are equal
    samples.grey = tuple(q.name not in colour and bool(np.all(layout.base[q.name] == layout.base[q.name][0]))
                         for q in model.family.params)
    layout = _drop_unused(layout, samples, model)
    fr = samples.reference_values(reference)

    fun = _Residual(samples, model, layout, resid, fr)
    rng = np.random.default_rng(seed)
    x_first = layout.clip(layout.to_x(layout.base))
    points = [x_first] + [layout.clip(rng.uniform(layout.lower, layout.upper)) for _ in range(int(starts) - 1)]
    jac = _GroupedJacobian(fun, layout)
    runs = []
    for i, x0 in enumerate(points):
        before = fun.count
        curve = [float(np.linalg.norm(fun(x0)))]
        from scipy.optimize import least_squares  # imported on first use: keeps `shadelab --help` light

        res = least_squares(fun, x0, jac=jac, bounds=(layout.lower, layout.upper), method="trf", x_scale="jac",
                            ftol=tol, xtol=tol, gtol=tol, max_nfev=max_nfev, callback=_recorder(curve))
        res.nfev = fun.count - before  # every evaluation of the start, the Jacobian's included
        value = float(np.linalg.norm(res.fun))
        runs.append((value, i, res, np.array(curve), x0))
    total = fun.count
    best = min(runs, key=lambda r: (r[0], r[1]))
    value, index, res, curve, _ = best
    fitted = Model(model.family, model.options, layout.to_values(res.x))
    starts_info = [
        FitStart(i, _params(layout, x0), _params(layout, r.x), v, int(r.nfev), int(r.status), str(r.message))
        for v, i, r, _, x0 in runs
    ]
    return FitResult(fitted, _params(layout, res.x), loss, value, curve, total, index, starts_info)


class _Residual:
    """The residual vector of a fit as a function of the optimiser's ``x``; counts its evaluations and
    remembers the last one (the Jacobian at an accepted step starts from it)."""

    def __init__(self, samples, model, layout, resid, fr):
        self.samples, self.model, self.layout, self.resid, self.fr = samples, model, layout, resid, fr
        self.count, self.last = 0, (None, None)

    def __call__(self, x):
        x_last, r_last = self.last
        if x_last is not None and np.array_equal(x, x_last):
            return r_last
        self.count += 1
        fm = self.samples.model_values(self.model, self.layout.p_list(x))
        r = self.resid(fm, self.fr)
        # Guard: a parameter at the edge of its range can overflow (exp, pow); a non-finite residual
        # would stop the optimiser, so it is replaced by a large finite one.
        r = np.where(np.isfinite(r), r, 1e6)
        self.last = (np.array(x, dtype=float), r)
        return r


class _GroupedJacobian:
    """Forward-difference Jacobian by groups of columns that move disjoint rows (module notes)."""

    def __init__(self, fun: _Residual, layout: _Layout):
        self.fun, self.upper = fun, layout.upper
        n = len(layout.lower)
        # which channels' rows column j moves: a colour parameter's column c only channel c (a formula
        # sees one channel at a time, docs/formulas.md), a shared parameter all three
        self.rows = np.zeros((n, 3), dtype=bool)
        self.groups, i = [], 0
        for _, per_channel, _ in layout.free:
            if per_channel:
                self.rows[i:i + 3] = np.eye(3, dtype=bool)
                self.groups.append([i, i + 1, i + 2])
                i += 3
            else:
                self.rows[i] = True
                self.groups.append([i])
                i += 1

    def _steps(self, x):
        h = np.sqrt(np.finfo(float).eps) * np.maximum(1.0, np.abs(x))
        return np.where(x + h > self.upper, -h, h)  # SciPy's 2-point step, turned inwards at the bound

    def __call__(self, x):
        f0 = self.fun(x)
        h = self._steps(x)
        J = np.zeros((f0.size, len(x)))
        channel = np.arange(f0.size) % 3
        for g in self.groups:
            xp = x.copy()
            xp[g] += h[g]
            df = self.fun(xp) - f0
            for j in g:
                rows = self.rows[j][channel]
                J[rows, j] = df[rows] / h[j]
        return J


def _recorder(curve: list):
    """A least_squares callback appending the loss after each iteration to ``curve``."""

    # SciPy passes the OptimizeResult only to a callback whose one parameter has this exact name.
    def record(intermediate_result):
        curve.append(float(np.sqrt(2.0 * intermediate_result.cost)))

    return record


def _params(layout: _Layout, x) -> dict:
    values = layout.to_values(x)
    out = {}
    for name, per_channel, _ in layout.free:
        v = values[name]
        out[name] = tuple(float(a) for a in v) if per_channel else float(v[0])
    return out
