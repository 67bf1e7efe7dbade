"""Text tables and the plot of the front."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from shadelab.analysis.labels import LEADER, place_labels

from .candidates import Candidate, SearchResult


def format_table(cands: Sequence[Candidate], title: str = "") -> str:
    """A plain-text table (one line per candidate): weight, ops, max error, RMSE, ns/eval, FLIP, ΔE."""
    head = f"{'form':<44} {'weight':>6} {'ops':>4} {'max err':>9} {'rmse':>9} {'ns/eval':>8} {'FLIP':>7} {'ΔE00':>6}"
    lines = [title, head, "-" * len(head)] if title else [head, "-" * len(head)]
    for c in cands:
        lines.append(
            f"{c.name[:44]:<44} {c.weight:>6.0f} {c.ops:>4d} {c.max_err:>9.4f} {c.rmse:>9.5f} "
            f"{c.ns_per_eval:>8.2f} {c.flip:>7.4f} {c.delta_e:>6.3f}"
        )
    return "\n".join(lines)


def format_comparison(rows: Sequence[dict]) -> str:
    lines = [f"{'published form':<22} {'weight':>6} {'max err':>9}   best front form at ≤ that weight"]
    for r in rows:
        fr = f"{r['front'] or '-'} (weight {r['front_weight']:.0f}, max err {r['front_max_err']:.4f})"
        lines.append(f"{r['published']:<22} {r['weight']:>6.0f} {r['max_err']:>9.4f}   {r['verdict']}: {fr}")
    bad = [r["published"] for r in rows if r["verdict"].startswith("does NOT")]
    lines.append("")
    lines.append("The front matches or dominates every published form at its cost." if not bad else
                 "The front does NOT match or dominate at their cost: " + ", ".join(bad) + ".")
    return "\n".join(lines)


def plot_front(result: SearchResult, path: str | Path) -> None:
    """Cost (add-equivalents) against maximum error (log scale): all candidates, the front as a step
    line, every published form labelled, written atomically to ``path`` (PNG or SVG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from shadelab.analysis.logaxes import log_scale
    from shadelab.render.image_io import atomic_path

    fig, ax = plt.subplots(figsize=(9.0, 5.6), dpi=120)
    floor = 1e-4  # error 0 (the exact forms) is drawn on this line
    c_all = result.candidates
    ax.scatter([c.weight for c in c_all], [max(c.max_err, floor) for c in c_all], s=12, c="0.65",
               label="searched candidates", zorder=1)
    fr = result.front
    ax.step([c.weight for c in fr], [max(c.max_err, floor) for c in fr], where="post", color="C0", lw=1.8,
            label="Pareto front (search)", zorder=2)
    ax.scatter([c.weight for c in fr], [max(c.max_err, floor) for c in fr], s=26, color="C0", zorder=2)
    first = {"published": True, "shadelab": True}
    labels = []
    for p in result.published:
        if p.source == "exact" and p.name != "pow":
            continue
        kind = "published" if p.source in ("published", "exact") else "shadelab"
        color = "C3" if kind == "published" else "C2"
        label = None
        if first[kind]:
            label = "published forms" if kind == "published" else "shadelab-fitted catalogue forms"
            first[kind] = False
        y = max(p.max_err, floor)
        ax.scatter([p.weight], [y], marker="D" if kind == "published" else "s", s=30, color=color,
                   edgecolor="k", linewidth=0.5, label=label, zorder=3)
        labels.append(ax.annotate(p.name + (" (exact)" if p.source == "exact" else ""), (p.weight, y),
                                  xytext=(4, 3), textcoords="offset points", fontsize=6.5, color=color,
                                  arrowprops=LEADER))
    ax.axhline(floor, color="0.5", ls=":", lw=0.8, label=f"error 0 (exact forms) drawn at {floor:g}")
    log_scale(ax, "y")
    ax.set_ylim(floor * 0.7, 1.0)
    ax.set_xlabel("cost per evaluation [add-equivalents: traced op counts × weights, pow = 20]")
    lo, hi = result.settings["n_range"]
    ax.set_ylabel(f"max |f − xⁿ| over θ ∈ [0, π/2] and n ∈ [{lo:g}, {hi:g}]  [absolute]")
    ax.set_title("Cheap forms of the specular power xⁿ: cost against error")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7.5, loc="lower left", framealpha=0.9)
    # fixed margins for the axis labels and ticks (inches: the figure's size is fixed), then the labels
    # placed inside the axes' frame; tight_layout measured the log axis's ticks and the labels before
    # their placement: 0.2 s of the figure's 0.65 s (2026-12-22)
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=0.78 / w, right=1 - 0.15 / w, bottom=0.58 / h, top=1 - 0.36 / h)
    place_labels(fig, ax, labels)
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lstrip(".") or "png")
    plt.close(fig)


def format_formulas(cands: Sequence[Candidate], title: str = "The forms in full") -> str:
    """Each form with its weighted cost, its max error (repr: every digit) and its full expression,
    coefficient constants c(n) in full precision (never truncated)."""
    lines = [title] if title else []
    for c in cands:
        lines.append(f"- {c.name}: weighted cost {c.weight:g} ({c.ops} ops), max error {c.max_err!r}")
        lines.append(f"    {c.expr}")
    return "\n".join(lines)
