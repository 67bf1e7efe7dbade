"""What a study's results say: rankings, a heat map, the paper's question, error against cost, and the
check against the published fits. :func:`summary` returns tables (lists of dicts) and figures (PNG
bytes) for the analysis report; :func:`write_report` writes them as files (``shadelab study --report``).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import sys
from pathlib import Path

import numpy as np

from shadelab.analysis.labels import LEADER
from shadelab.analysis.study.results import load_results
from shadelab.analysis.study.spec import LOSSES

__all__ = ["PAPER_PAIRS", "literature_check", "pareto_front", "ranking", "summary", "write_report"]

#: The paper's question as pairs (a, b): does b fit better than a? "physical" stands for the best
#: (lowest median) physically based model of the study.
PAPER_PAIRS = (
    ("phong", "blinn", "mirror lobe (R·V) against half-vector lobe (N·H)"),
    ("phong_normalized", "blinn_normalized", "the same, energy-normalised"),
    ("phong", "phong_normalized", "Phong unnormalised against normalised"),
    ("blinn", "blinn_normalized", "Blinn unnormalised against normalised"),
    ("phong", "physical", "Phong against the best physically based model"),
    ("blinn", "physical", "Blinn against the best physically based model"),
)
PHYSICAL = ("torrance_sparrow", "cook_torrance", "ggx", "beckmann", "he", "low_microfacet", "sgd")


def _fits(rows, loss):
    return [r for r in rows if r["kind"] == "fit" and r["loss"] == loss and not r["error"]]


def _table(rows, loss):
    """{model: {material: err under loss}} for successful fits."""
    out = {}
    for r in _fits(rows, loss):
        out.setdefault(r["model"], {})[r["material"]] = r[f"err_{loss}"]
    return out


def ranking(rows, loss: str) -> list[dict]:
    """Models by mean error under ``loss`` over the materials (median, quartiles, image scores)."""
    out = []
    for model, errs in _table(rows, loss).items():
        e = np.array(list(errs.values()))
        img = [r for r in _fits(rows, loss) if r["model"] == model]
        out.append({"model": model, "materials": len(e), "mean": float(e.mean()), "median": float(np.median(e)),
                    "p25": float(np.percentile(e, 25)), "p75": float(np.percentile(e, 75)),
                    "flip": float(np.mean([r["flip"] for r in img])),
                    "delta_e_itp": float(np.mean([r["delta_e_itp"] for r in img]))})
    return sorted(out, key=lambda r: r["mean"])


def _physical_best(table):
    cands = [m for m in table if m.split("[")[0] in PHYSICAL]
    return min(cands, key=lambda m: np.median(list(table[m].values())), default=None)


def paper_table(rows, loss: str) -> list[dict]:
    """The paper's question (:data:`PAPER_PAIRS`): wins of b over a and the median ratio err_b / err_a."""
    table = _table(rows, loss)
    best = _physical_best(table)
    out = []
    for a, b, what in PAPER_PAIRS:
        b = best if b == "physical" else b
        if a not in table or b not in table:
            continue
        common = sorted(set(table[a]) & set(table[b]))
        ea, eb = np.array([table[a][m] for m in common]), np.array([table[b][m] for m in common])
        out.append({"question": what, "a": a, "b": b, "materials": len(common),
                    "b_better": int(np.sum(eb < ea)), "median_ratio_b_over_a": float(np.median(eb / ea)),
                    "mean_a": float(ea.mean()), "mean_b": float(eb.mean())})
    return out


def _costs(rows):
    return {r["model"]: r for r in rows if r["kind"] == "cost" and not r["error"]}


def pareto_front(points: list[tuple[str, float, float]]) -> list[str]:
    """Names of the points (name, cost, error) not dominated by a cheaper-or-equal, better-or-equal one."""
    front, best = [], np.inf
    for name, _, err in sorted(points, key=lambda p: (p[1], p[2])):
        if err < best:
            front.append(name)
            best = err
    return front


def cost_table(rows, loss: str) -> list[dict]:
    costs = _costs(rows)
    rank = {r["model"]: r for r in ranking(rows, loss)}
    pts = [(m, costs[m]["ops"], rank[m]["median"]) for m in rank if m in costs]
    front = set(pareto_front(pts))
    return [{"model": m, "ops": c, "ops_weighted": costs[m]["ops_weighted"], "ns_per_eval": costs[m]["ns_per_eval"],
             "median_error": e, "pareto": m in front} for m, c, e in sorted(pts, key=lambda p: p[1])]


def literature_check(rows, meta: dict) -> list[dict]:
    """Each study fit against every published fit of the same material on the same registry model and
    options (:func:`shadelab.models.library.material_fits`), both under the fit's loss on the study's
    samples. ``study_better`` is ``err_study <= err_published`` (within 1e-12 relative)."""
    from shadelab.analysis.study.task import losses_of
    from shadelab.models.library import get_material, material_fits
    from shadelab.models.registry import get_model

    samples = tuple(meta.get("spec", {}).get("samples", (16, 12, 8, 80.0)))
    out = []
    for r in rows:
        if r["kind"] != "fit" or r["error"]:
            continue
        mine = get_model(r["family"], **json.loads(r["options"]))
        for source, mf in material_fits(r["material"]).items():
            if not mf.available or mf.model != r["family"]:
                continue
            pub = get_material(r["material"], source)
            if pub.options != mine.options:
                continue
            e_pub = losses_of(pub, r["material"], samples)[f"err_{r['loss']}"]
            e = r[f"err_{r['loss']}"]
            out.append({"model": r["model"], "material": r["material"], "loss": r["loss"], "published": source,
                        "err_study": e, "err_published": e_pub, "study_better": bool(e <= e_pub * (1 + 1e-12))})
    return out


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return buf.getvalue()


def heatmap_png(rows, loss: str) -> bytes:
    """Materials × models, log10 of the error under ``loss`` (models in ranking order)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    table = _table(rows, loss)
    models = [r["model"] for r in ranking(rows, loss)]
    mats = sorted({m for t in table.values() for m in t})
    z = np.array([[table[mo].get(ma, np.nan) for mo in models] for ma in mats])
    fig, ax = plt.subplots(figsize=(1.0 + 0.45 * len(models), 1.0 + 0.22 * len(mats)))
    im = ax.imshow(np.log10(z), aspect="auto", cmap="viridis")
    ax.set_xticks(range(len(models)), [m.split("[")[0] for m in models], rotation=60, ha="right", fontsize=7)
    ax.set_yticks(range(len(mats)), mats, fontsize=7)
    fig.colorbar(im, ax=ax, label=f"log10 {loss} error")
    ax.set_title(f"fitted error per material and model ({loss})", fontsize=9)
    return _png(fig)


def cost_png(rows, loss: str) -> bytes:
    """Median error against op count, the Pareto front joined."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tab = cost_table(rows, loss)
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    labels = []
    for r in tab:
        ax.scatter(r["ops"], r["median_error"], c="C3" if r["pareto"] else "C0", s=22)
        labels.append(ax.annotate(r["model"].split("[")[0], (r["ops"], r["median_error"]), fontsize=7,
                                  xytext=(3, 2), textcoords="offset points", arrowprops=LEADER))
    front = [r for r in tab if r["pareto"]]
    ax.plot([r["ops"] for r in front], [r["median_error"] for r in front], "C3--", lw=1, label="Pareto front")
    from shadelab.analysis.logaxes import log_scale

    ax.set_xscale("log")
    log_scale(ax, "y")
    # plain numbers at round values; no labels on the minor ticks (they collided on a log axis)
    from matplotlib.ticker import FixedLocator, NullFormatter, ScalarFormatter

    ops = [r["ops"] for r in tab]
    ax.xaxis.set_major_locator(FixedLocator([t for t in (10, 20, 30, 50, 100, 200, 300, 500, 1000, 2000)
                                             if min(ops) / 1.5 <= t <= max(ops) * 1.5]))
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("operations per evaluation (3 channels)")
    ax.set_ylabel(f"median {loss} error over materials")
    ax.legend(fontsize=8, loc="lower left")
    ax.margins(0.12, 0.15)  # room for the labels inside the axes
    fig.tight_layout()
    from shadelab.analysis.labels import place_labels

    place_labels(fig, ax, labels)
    return _png(fig)


def _figures_key(rows) -> str:
    """Digest of what the study's figures are drawn from: the rows, this module's, the label placer's and
    the log axes' code, and Matplotlib's version (a figure drawn by other code or another Matplotlib is drawn anew)."""
    import matplotlib

    from shadelab.analysis import labels, logaxes

    h = hashlib.sha256(repr(rows).encode())
    for mod in (sys.modules[__name__], labels, logaxes):
        h.update(Path(mod.__file__).read_bytes())
    h.update(matplotlib.__version__.encode())
    return h.hexdigest()[:20]


def _cached_png(key: str, name: str, draw) -> bytes:
    """``draw()``'s PNG, kept in the user's cache (``$XDG_CACHE_HOME/shadelab/figures``, default
    ``~/.cache``) under ``key``: the 100-material heat maps take seconds to draw and the shipped results
    do not change between reports. A cache that cannot be read or written is skipped."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    path = Path(base) / "shadelab" / "figures" / f"study-{key}-{name}.png"
    with contextlib.suppress(OSError):
        return path.read_bytes()
    png = draw()
    with contextlib.suppress(OSError):
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        tmp.write_bytes(png)
        os.replace(tmp, path)
    return png


def summary(results, *, literature: bool = True) -> dict:
    """Tables and figures of a study's results.

    Parameters
    ----------
    results : path or (rows, meta)
        A results file/folder (:func:`~shadelab.analysis.study.results.load_results`) or its rows and
        metadata.

    Returns
    -------
    dict
        ``meta``; per loss present ``ranking[loss]``, ``paper[loss]``, ``cost[loss]`` (lists of dicts),
        ``heatmap_png[loss]``, ``cost_png[loss]`` (PNG bytes); ``literature`` (list of dicts),
        ``errors`` (rows of failed tasks).
    """
    rows, meta = results if isinstance(results, tuple) else load_results(results)
    losses = [l for l in LOSSES if _fits(rows, l)]
    out = {"meta": meta, "losses": losses, "ranking": {}, "paper": {}, "cost": {}, "heatmap_png": {},
           "cost_png": {}, "errors": [r for r in rows if r["error"]]}
    key = _figures_key(rows)
    for loss in losses:
        out["ranking"][loss] = ranking(rows, loss)
        out["paper"][loss] = paper_table(rows, loss)
        out["cost"][loss] = cost_table(rows, loss)
        out["heatmap_png"][loss] = _cached_png(key, f"heatmap-{loss}", lambda loss=loss: heatmap_png(rows, loss))
        if out["cost"][loss]:
            out["cost_png"][loss] = _cached_png(key, f"cost-{loss}", lambda loss=loss: cost_png(rows, loss))
    out["literature"] = literature_check(rows, meta) if literature else []
    return out


def _md(rows: list[dict]) -> str:
    if not rows:
        return "(none)\n"
    keys = list(rows[0])

    def fmt(v):
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(fmt(r[k]) for k in keys) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def write_report(results, folder) -> list[Path]:
    """Write :func:`summary` into ``folder``: ``study.md`` (every table) and the PNG figures."""
    s = summary(results)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    meta = s["meta"]
    text = [f"# Model study\n\nCommand: `{meta.get('command', '?')}`  \nDate: {meta.get('date', '?')}  \n"
            f"CPU: {meta.get('cpu', '?')}  \nWorkers: {meta.get('workers', '?')}  \n"
            f"Versions: {json.dumps(meta.get('versions', {}))}\n"]
    for loss in s["losses"]:
        text.append(f"\n## Ranking under {loss}\n\n" + _md(s["ranking"][loss]))
        text.append(f"\n## The paper's question ({loss})\n\n" + _md(s["paper"][loss]))
        text.append(f"\n## Error against cost ({loss})\n\n" + _md(s["cost"][loss]))
        for key, name in (("heatmap_png", f"heatmap_{loss}.png"), ("cost_png", f"cost_{loss}.png")):
            if loss in s[key]:
                (folder / name).write_bytes(s[key][loss])
                written.append(folder / name)
                text.append(f"\n![{name}]({name})\n")
    lit = s["literature"]
    if lit:
        n_ok = sum(r["study_better"] for r in lit)
        text.append(f"\n## Against the published fits\n\nStudy fit at least as good in {n_ok} of {len(lit)} "
                    f"(model, material, published fit) pairs ({100 * n_ok / len(lit):.0f} %).\n\n" + _md(lit))
    if s["errors"]:
        text.append("\n## Failed tasks\n\n" + _md([{"id": r["id"], "error": r["error"]} for r in s["errors"]]))
    (folder / "study.md").write_text("".join(text), encoding="utf-8")
    written.append(folder / "study.md")
    return written
