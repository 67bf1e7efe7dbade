"""Small expression trees over s = k·n(1 − x): enumeration, code generation, fitting.

A tree is a nested tuple: the leaves ``("s",)`` and ``("c",)`` (a fitted constant), the unary nodes
``("sq", a)`` and ``("max0", a)``, and the binary nodes ``(op, a, b)`` with op in + − × ÷. Its text
(:func:`tree_text`) is fully parenthesised, e.g. ``(c / (c + sq(s)))``, and names the candidate.
The Python source of its formula is generated from the tree itself (:func:`tree_source`): each
division is emitted as a guarded ``_div(a, b)`` where the tree has a ÷ node.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np
from scipy.optimize import minimize

from shadelab.mathops import TINY, formula, select

from .fitting import fit_grid

_BINARY = ("+", "-", "*", "/")
_UNARY = ("sq", "max0")
S_LEAF, C_LEAF = ("s",), ("c",)


def tree_text(tree: tuple) -> str:
    """The fully parenthesised text of a tree: ``s``, ``c``, ``sq(a)``, ``max0(a)``, ``(a op b)``."""
    if len(tree) == 1:
        return tree[0]
    if len(tree) == 2:
        return f"{tree[0]}({tree_text(tree[1])})"
    return f"({tree_text(tree[1])} {tree[0]} {tree_text(tree[2])})"


def _trees(size: int) -> Iterator[tuple[tuple, str]]:
    """All (tree, text) with ``size`` nodes (canonical: commutative children ordered by text, no
    operation on constants alone, no max0 of a square or of a max0)."""
    if size == 1:
        yield S_LEAF, "s"
        yield C_LEAF, "c"
        return
    for op in _UNARY:
        for sub, text in _trees(size - 1):
            if sub == C_LEAF or (op == "max0" and sub[0] in _UNARY):
                continue
            yield (op, sub), f"{op}({text})"
    for left in range(1, size - 1):
        for a, ta in _trees(left):
            for b, tb in _trees(size - 1 - left):
                if a == C_LEAF and b == C_LEAF:
                    continue
                for op in _BINARY:
                    if op in "+*" and ta > tb:
                        continue
                    if ta == tb and op in "-/":
                        continue
                    yield (op, a, b), f"({ta} {op} {tb})"


def tree_source(tree: tuple) -> tuple[str, int]:
    """(Python expression of the tree, number of constants): constants are numbered c0, c1, … from
    left to right, squares are ``_sq(a)``, max0 is ``np.maximum(0.0, a)`` and every division is the
    guarded ``_div(a, b)``."""
    count = 0

    def emit(node):
        nonlocal count
        head = node[0]
        if head == "s":
            return "s"
        if head == "c":
            count += 1
            return f"c{count - 1}"
        if head == "sq":
            return f"_sq({emit(node[1])})"
        if head == "max0":
            return f"np.maximum(0.0, {emit(node[1])})"
        a, b = emit(node[1]), emit(node[2])
        return f"_div({a}, {b})" if head == "/" else f"({a} {head} {b})"

    code = emit(tree)
    return code, count


@formula
def _sq(a):
    return a * a


@formula
def select_pos(b):
    """A denominator kept away from 0 (sign kept): guards a division by a fitted expression."""
    return select(b >= 0.0, np.maximum(b, TINY), np.minimum(b, -TINY))


@formula
def _div(a, b):
    """``a / b`` with the denominator floored at ±TINY: a fitted constant may put a zero of the
    denominator inside [0, 1]; the floor keeps the value finite and the fit then rejects it."""
    return a / select_pos(b)


def tree_core(tree: tuple) -> tuple[Callable, int]:
    """The formula ``core(x, n, k, c0, c1, …)`` of a tree (s = k·n(1 − x)) and its number of
    coefficients (k and the constants)."""
    code, k = tree_source(tree)
    params = ", ".join(["k"] + [f"c{i}" for i in range(k)])
    src = f"def core(x, n, {params}):\n    s = (k * n) * (1.0 - x)\n    return {code}\n"
    env = {"np": np, "_sq": _sq, "_div": _div}
    exec(compile(src, f"<shadelab.search tree {tree_text(tree)}>", "exec"), env)  # noqa: S102 (generated formula)
    return formula(env["core"]), k + 1


def enumerate_trees(max_size: int = 6) -> list[tuple]:
    """Distinct trees of up to ``max_size`` nodes that use s, deduplicated by value fingerprint."""
    rng = np.random.default_rng(12345)  # fingerprints only: fixed, independent of the search seed
    s = rng.uniform(0.05, 6.0, 9)  # wide enough that every max0 kink is crossed
    seen, out = set(), []
    for size in range(1, max_size + 1):
        for tree, text in _trees(size):
            if "s" not in text:
                continue
            core, k = tree_core(tree)
            consts = np.linspace(0.7, 1.9, k)
            x = 1.0 - s / 10.0
            with np.errstate(all="ignore"):
                v = np.asarray(core(x, 10.0, *consts), float)
            if not np.all(np.isfinite(v)) or np.ptp(v) < 1e-9:
                continue
            key = tuple(np.round(v, 9))
            if key in seen:
                continue
            seen.add(key)
            out.append(tree)
    return out


def fit_tree(tree: tuple, ns, rng, restarts: int, maxiter: int) -> tuple[np.ndarray, float]:
    """Coefficients (k, c…) of a tree minimising the largest error over all ``ns`` at once (the
    screen of the search), from ``restarts`` random starts of ``rng``."""
    core, k = tree_core(tree)
    # all exponents in one flat evaluation: one call of the tree per objective value
    xs = [fit_grid(n, 240) for n in ns]
    X = np.concatenate(xs)
    Nn = np.concatenate([np.full(len(x), float(n)) for x, n in zip(xs, ns, strict=True)])
    T = X**Nn

    def obj(p):
        worst = float(np.abs(np.asarray(core(X, Nn, *p), float) - T).max())
        return worst if np.isfinite(worst) else 1e9

    best_p, best = None, np.inf
    for _ in range(restarts):
        p0 = np.concatenate([[rng.uniform(0.1, 1.5)], rng.uniform(-2.0, 2.0, k - 1)])
        with np.errstate(all="ignore"):
            r = minimize(obj, p0, method="Nelder-Mead", options={"maxiter": maxiter, "xatol": 1e-6, "fatol": 1e-9})
        if r.fun < best:
            best, best_p = float(r.fun), np.asarray(r.x, float)
    return best_p, best
