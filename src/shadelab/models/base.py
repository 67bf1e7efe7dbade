"""The model interface: parameters, options, the model family and the evaluated model.

A *family* (one registry entry, e.g. ``ggx``) has numeric parameters (sliders: ``alpha``, ``kd`` …)
and string options that choose terms (``fresnel="schlick"``). :meth:`ModelFamily.build` turns a
choice of options into one formula, the model's **cosine-weighted BRDF**

    fcos(nx, ny, nz, lx, ly, lz, vx, vy, vz, p) = f(N, L, V) · max(N·L, 0)

written with :mod:`shadelab.mathops` so that it evaluates on arrays, compiles in kernels and is
traced by the op counter. ``p`` holds one channel's parameter values in the family's declared order.
The classic models in the paper's intensity form may return a nonzero ``fcos`` where ``N·L ≤ 0``
(their ungated specular term), which is why ``fcos`` rather than ``f`` is the primary formula: the
integral formula sums ``Il · fcos`` over the lights, and ``f = fcos / (N·L)`` above the horizon.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from shadelab import geometry
from shadelab.errors import ShadelabError
from shadelab.mathops import TINY


@dataclass(frozen=True)
class Param:
    """A numeric model parameter: what a slider, a fit and a scene file know about it."""

    name: str
    default: float | tuple[float, float, float]
    low: float
    high: float
    doc: str
    color: bool = False  # accepts an RGB triple
    scale: str = "linear"  # "log" for exponents and roughness (how sliders and fits step)
    #: what lobe width the parameter measures, for :func:`shadelab.models.translate`: "slope"
    #: (Beckmann/GGX α, m), "exponent_nh" ((N·H)ⁿ), "exponent_rv" ((R·V)ⁿ), "perceptual" (α = r²);
    #: "lobe" (a lobe width with no documented conversion: He's σ0, Löw's B);
    #: "" = inferred from the name (alpha, alpha_x, alpha_y, m → slope; n, nu, nv → exponent_nh;
    #: roughness → perceptual)
    width: str = ""
    #: False for a setting of the light rather than of the surface (He's wavelength): fits hold it
    #: unless it is named in their ``free`` list. He's λ is also redundant with a common scale of
    #: σ0 and τ (the model depends on σ0/λ and τ/λ only), so fitting it too is degenerate.
    fitted: bool = True
    #: False for a coefficient the formula does not read (the paper's ambient ka: the integral
    #: formula's Ia·ka term lies outside fcos); the kernels then read it from channel 0 alone
    in_formula: bool = True

    def coerce(self, value, model: str) -> np.ndarray:
        """Validate a user value and return it per channel, shape (3,).

        Booleans are refused (``kd = true`` is a mistake, not 1.0), and so are integers too large for
        a float (``10**400``: an OverflowError in NumPy)."""
        shown = repr(value) if len(repr(value)) <= 60 else repr(value)[:57] + "..."
        try:
            items = list(value) if isinstance(value, (list, tuple, np.ndarray)) and np.ndim(value) == 1 else [value]
            arr = np.asarray(value, dtype=float)
            if any(isinstance(v, (bool, np.bool_)) for v in items) or np.asarray(value).dtype == bool:
                raise TypeError
        except (TypeError, ValueError, OverflowError):
            raise ShadelabError(f"{model}: parameter {self.name} must be a number, got {shown}") from None
        if arr.ndim == 0:
            arr = np.repeat(arr, 3)
        elif arr.shape == (3,) and self.color:
            pass
        elif arr.shape == (3,):
            raise ShadelabError(f"{model}: parameter {self.name} is one number, not an RGB triple")
        else:
            raise ShadelabError(f"{model}: parameter {self.name} must be a number or an RGB triple")
        if not np.all(np.isfinite(arr)):
            raise ShadelabError(f"{model}: parameter {self.name} must be finite, got {value!r}")
        if np.any(arr < self.low) or np.any(arr > self.high):
            raise ShadelabError(
                f"{model}: parameter {self.name}={_fmt(value)} is outside its range [{self.low:g}, {self.high:g}]"
            )
        return arr


@dataclass(frozen=True)
class Option:
    """A string option that chooses a term (``fresnel``, ``masking``, ``power`` …)."""

    name: str
    choices: tuple[str, ...]
    default: str
    doc: str

    def check(self, value, model: str) -> str:
        # not a string (an array, a number): one clear error, never NumPy's ambiguous truth value
        if not isinstance(value, str) or value not in self.choices:
            raise ShadelabError(
                f"{model}: unknown {self.name} {value!r}; choose one of: {', '.join(self.choices)}"
            )
        return value


def _fmt(value) -> str:
    arr = np.asarray(value, dtype=float)
    return f"{float(arr):g}" if arr.ndim == 0 else "[" + ", ".join(f"{v:g}" for v in arr.ravel()) + "]"


@dataclass(frozen=True)
class ModelFamily:
    """One registry entry. ``doc`` is the manual: formula, parameters, citation, known flaws."""

    name: str
    build: Callable[..., Callable]  # options -> fcos formula
    params: tuple[Param, ...]
    options: tuple[Option, ...] = ()
    category: str = "classic"  # classic | physical | empirical | diffuse | cheap
    summary: str = ""
    citation: str = ""
    doc: str = ""
    #: properties the model claims, each a bool or a function of the options dict
    energy_conserving: bool | Callable[[dict], bool] = False
    reciprocal: bool | Callable[[dict], bool] = True
    #: why a property does not hold, for the validation table
    caveats: dict[str, str] = field(default_factory=dict)
    #: optional importance-sampling hint for Monte Carlo integration: ``sampler(options, values)``
    #: returns ``(kind, alpha_x, alpha_y, spec_weight)`` with kind "ggx" or "beckmann" (lobe about N,
    #: values per channel arrays) or None; see :mod:`shadelab.analysis.validation`
    sampler: Callable[[dict, dict], tuple | None] | None = None
    #: parameters the formula is affine in, each with the others fixed, for every option and value:
    #: ``fcos(p) = fcos(p|k=0) + p_k·(fcos(p|k=1) − fcos(p|k=0))`` (tested over the registry). Where such a
    #: parameter is the only one that differs between the colour channels (a coloured kd, a grey lobe),
    #: the kernels evaluate the formula twice a light instead of three times (one formula copy less to
    #: compile; LLVM had already merged the copies' shared arithmetic at run time) and form the three
    #: channels from the two
    affine: tuple[str, ...] = ()
    #: ``unread(options)``: the parameters the formula does not read with these options (a Fresnel form's
    #: parameters under another form); the kernels read those from channel 0 alone. None: it reads all
    #: (but those with ``Param.in_formula`` False). Tested over the registry.
    unread: Callable[[dict], tuple[str, ...]] | None = None

    def unread_params(self, options: dict) -> set[str]:
        """The parameters the formula with ``options`` does not read (``unread`` and ``Param.in_formula``)."""
        names = set(self.unread(options)) if self.unread is not None else set()
        return {p.name for p in self.params if not p.in_formula or p.name in names}

    @functools.cached_property
    def _formulas(self) -> dict:
        return {}

    def formula(self, options: dict) -> Callable:
        key = tuple(sorted(options.items()))
        cache = self._formulas
        if key not in cache:
            cache[key] = self.build(**options)
        return cache[key]

    def param(self, name: str) -> Param:
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(name)

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)

    def claims(self, prop: str, options: dict) -> bool:
        value = getattr(self, prop)
        return bool(value(options) if callable(value) else value)

    def make(self, **kwargs) -> Model:
        """A model of this family with options and parameters set by keyword (unset ones take defaults);
        see :func:`shadelab.models.registry.get_model`."""
        options = {o.name: o.default for o in self.options}
        values = {}
        by_name = {p.name: p for p in self.params}
        opt_by_name = {o.name: o for o in self.options}
        for key, value in kwargs.items():
            if key in opt_by_name:
                options[key] = opt_by_name[key].check(value, self.name)
            elif key in by_name:
                values[key] = by_name[key].coerce(value, self.name)
            else:
                valid = ", ".join(list(by_name) + list(opt_by_name)) or "none"
                raise ShadelabError(f"{self.name}: unknown parameter {key!r}; valid: {valid}")
        for p in self.params:
            if p.name not in values:
                values[p.name] = p.coerce(p.default, self.name)
        return Model(self, options, values)


class Model:
    """A family with chosen options and parameter values, ready to evaluate.

    ``f(N, L, V)`` is the BRDF (cosine excluded), ``fcos`` the cosine-weighted BRDF; both take
    direction arrays of shape ``(..., 3)`` (any length: they are normalised, a zero-length vector
    gives 0) and return RGB values of shape ``(..., 3)``.
    """

    def __init__(self, family: ModelFamily, options: dict, values: dict[str, np.ndarray]):
        self.family = family
        self.options = dict(options)
        self.values = {k: np.array(v, dtype=float) for k, v in values.items()}
        self.formula = family.formula(self.options)

    # --- description ---------------------------------------------------------------------------
    @property
    def name(self) -> str:
        return self.family.name

    def __repr__(self) -> str:
        opts = "".join(f", {k}={v!r}" for k, v in self.options.items())
        pars = "".join(f", {k}={_fmt(_compact(v))}" for k, v in self.values.items())
        return f"get_model({self.name!r}{opts}{pars})"

    def _repr_html_(self):
        from shadelab.surfaces.notebook import model_html

        return model_html(self)

    def params(self) -> dict:
        """Parameter values, a float for grey values and an RGB tuple otherwise."""
        return {k: _compact(v) for k, v in self.values.items()}

    def param_matrix(self, dtype=np.float64) -> np.ndarray:
        """Parameter values per channel, shape ``(3, n_params)``, C-contiguous (kernel input)."""
        cols = [self.values[p.name] for p in self.family.params]
        if not cols:
            return np.zeros((3, 1), dtype=dtype)
        return np.ascontiguousarray(np.stack(cols, axis=-1), dtype=dtype)

    def replace(self, **params) -> Model:
        """A copy with some parameter values (or options) changed (validated)."""
        return self.family.make(**{**self.options, **self.params(), **params})

    @property
    def ka(self) -> np.ndarray:
        """Ambient coefficient per channel (the model's ``ka`` if it has one, else 0)."""
        return self.values.get("ka", np.zeros(3))

    def claims(self, prop: str) -> bool:
        return self.family.claims(prop, self.options)

    # --- evaluation ----------------------------------------------------------------------------
    def fcos(self, N, L, V) -> np.ndarray:
        """Cosine-weighted BRDF ``f · max(N·L, 0)`` (or the paper's ungated intensity term)."""
        N, L, V = (geometry.normalize(np.asarray(a, dtype=float)) for a in (N, L, V))
        shape = np.broadcast_shapes(N.shape, L.shape, V.shape)[:-1]
        comps = [a[..., i, None] for a in (N, L, V) for i in range(3)]
        p = [self.values[q.name] for q in self.family.params]
        with np.errstate(all="ignore"):  # np.where evaluates the discarded branch too
            out = self.formula(*comps, p)
        return np.array(np.broadcast_to(out, shape + (3,)), dtype=float)

    def f(self, N, L, V) -> np.ndarray:
        """The BRDF value (cosine excluded); 0 below the horizon of ``L``."""
        fc = self.fcos(N, L, V)
        nl = geometry.dot(geometry.normalize(np.asarray(N, float)), geometry.normalize(np.asarray(L, float)))
        nl = np.broadcast_to(nl, fc.shape[:-1])[..., None]
        # Guard: f = fcos / cos θi is undefined at and below the horizon, where f is 0 by definition.
        with np.errstate(all="ignore"):
            return np.where(nl > TINY, fc / np.maximum(nl, TINY), 0.0)


def _compact(v: np.ndarray):
    v = np.asarray(v, dtype=float)
    return float(v[0]) if np.all(v == v[0]) else tuple(float(x) for x in v)

