"""The search for cheaper forms of the specular power: measure, fit, enumerate, and a Pareto front.

The paper's open problem — find BRDF forms that stay realistic and compute cheaply — is posed here
as a two-objective search over cheap expressions for the target ``x**n`` (x = R·V or N·H) over one
range of exponents (default n ∈ [10, 1000], the same in quick and full runs):

- **error**: function-space error against ``x**n`` over θ ∈ [0, π/2] (x = cos θ) — the largest
  absolute error over 17 log-spaced exponents of the range — and, for the forms on the front,
  image-space error on the default scene (HDR-FLIP and mean CIEDE2000 against the exact render);
- **cost**: the *weighted cost*, the per-evaluation operation count of the formula traced by
  :mod:`shadelab.analysis.opcount` and weighted in add-equivalents (its ``WEIGHTS``: add/mul/cmp/select
  1, div/sqrt 4, exp/log 10, pow 20; work on n alone is per-material setup and not counted), and the
  measured throughput of the formula compiled with Numba.

Every candidate is a real :func:`~shadelab.mathops.formula`, so it is traced, compiled, rendered and
emitted as C, GLSL or Python (:mod:`.emitter`) like the catalogue's forms. Candidates come from

1. **parametric families** (:mod:`.families`: series corrections inside exp, polynomial and
   rational bases under repeated squaring up to m = 256, linear bases, Horner polynomials in
   s = n(1 − x), the catalogue's shapes) whose coefficients are fitted per exponent (minimax over θ,
   :mod:`.fitting`) and then as closed forms ``c(n) = c0 + c1/n + c2/n² + c3/n³`` (least squares over
   the exponents, full float precision);
2. an **enumeration of small expression trees** (:mod:`.trees`) over s = k·n(1 − x) and constants,
   with +, −, ×, ÷, max(·, 0) and squaring, fitted from seeded random starts
   (``numpy.random.default_rng(seed)``: the same seed gives the same front);
3. the exact forms: the library ``pow`` and, for integer n, binary exponentiation at the cost of its
   worst exponent in the range.

The published forms of :mod:`shadelab.terms.cheap` are measured the same way and drawn on the same
plot; :func:`compare_published` states for each whether the front matches or dominates it at its
own cost.

Modules: ``metrics`` (error and cost of one form), ``fitting`` (coefficients), ``families``,
``trees``, ``candidates``, ``engine`` (the search), ``front`` (Pareto front, verdicts), ``timing``
(measured ns/eval), ``evidence`` (renders), ``output`` (tables, plot), ``model`` (a complete BRDF as
target), ``emitter`` (C, GLSL, Python source of a form).
"""

from __future__ import annotations

from shadelab.errors import ShadelabError

from .candidates import Candidate, SearchResult
from .emitter import LANGUAGES, emit, emit_all, function_name
from .engine import DEFAULT_N_RANGE, parse_n_range, search
from .evidence import compile_speedups, evidence_forms, image_evidence, speedup_models, speedups
from .families import parametric_families
from .fitting import FIT_NS, best_closed_form, closed_form, fit_catalogue, fit_closed_form, fit_per_n
from .front import compare_published, pareto_front
from .metrics import N_GRID, angle_grid, catalogue_table, op_cost, power_metrics
from .model import search_model
from .output import format_comparison, format_formulas, format_table, plot_front
from .timing import fcos_throughput, throughput
from .trees import enumerate_trees, tree_core, tree_source, tree_text

__all__ = [
    "N_GRID", "angle_grid", "power_metrics", "op_cost", "catalogue_table", "Candidate", "SearchResult",
    "fit_per_n", "fit_closed_form", "best_closed_form", "closed_form", "fit_catalogue", "FIT_NS",
    "parametric_families", "enumerate_trees", "tree_core", "tree_source", "tree_text", "search",
    "DEFAULT_N_RANGE", "pareto_front", "compare_published", "throughput", "image_evidence", "plot_front",
    "format_table", "format_comparison", "format_formulas", "parse_n_range", "search_model", "evidence_forms",
    "speedups", "speedup_models", "compile_speedups", "fcos_throughput", "emit", "emit_all", "function_name",
    "LANGUAGES", "ShadelabError",
]
