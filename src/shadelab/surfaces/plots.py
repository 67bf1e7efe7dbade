"""Figures shared by the report, the CLI and the docs (matplotlib, Agg backend).

Conventions: every axis is labelled with its unit, every figure with several curves has a legend,
and a model keeps its colour across all figures (:func:`model_color`). BRDF values are shown as
luminance ``Y = 0.2126 R + 0.7152 G + 0.0722 B`` (Rec. 709) of the RGB value.
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from shadelab.analysis.logaxes import log_scale  # noqa: E402
from shadelab.geometry import spherical_direction  # noqa: E402

LUMA = np.array([0.2126, 0.7152, 0.0722])
_PALETTE = plt.get_cmap("tab10").colors + plt.get_cmap("Dark2").colors + plt.get_cmap("Set1").colors

plt.rcParams.update({
    "figure.dpi": 110, "savefig.dpi": 110, "font.size": 9, "axes.titlesize": 10, "axes.grid": True,
    "grid.alpha": 0.3, "legend.fontsize": 8, "figure.autolayout": False,
    # titles at the top of their axes: no figure here has tick labels above its axes, and the automatic
    # placement measured every titled axes' y-axis ticks at each draw (0.9 s of the cost-vs-n figure's
    # 1.5 s with its log axes, 2026-12-21)
    "axes.titley": 1.0,
})


def model_color(name: str):
    """A fixed colour per model name (registry order), the same in every figure."""
    from shadelab.models.registry import REGISTRY

    names = list(REGISTRY)
    idx = names.index(name) if name in names else (sum(map(ord, name)) % len(_PALETTE))
    return _PALETTE[idx % len(_PALETTE)]


def luminance(rgb) -> np.ndarray:
    return np.asarray(rgb) @ LUMA


#: the margin drawn around a figure before :func:`to_png` crops it (inches; artists placed outside the
#: figure, a suptitle above it or a legend beside it, fit in it)
_MARGIN = 1.5
#: the white border :func:`to_png` leaves around the content (inches, Matplotlib's ``pad_inches``)
_PAD = 0.1


def to_png(fig) -> bytes:
    """Render and close a figure, cropped to its content as ``savefig(bbox_inches="tight")`` does.

    Drawn once on a canvas with a margin of :data:`_MARGIN` inches around the figure, then cropped to the
    pixels that are not the background, plus :data:`_PAD`: ``bbox_inches="tight"`` draws the figure
    twice (once to measure the artists' extents), which was 45 % of the report's figure time."""
    from matplotlib.transforms import Bbox
    from PIL import Image

    w, h = fig.get_size_inches()
    dpi = fig.dpi if plt.rcParams["savefig.dpi"] == "figure" else float(plt.rcParams["savefig.dpi"])
    buf = io.BytesIO()
    fig.savefig(buf, format="raw", bbox_inches=Bbox.from_extents(-_MARGIN, -_MARGIN, w + _MARGIN, h + _MARGIN),
                pad_inches=0, dpi=dpi)
    plt.close(fig)
    cw, ch = int(round((w + 2 * _MARGIN) * dpi)), int(round((h + 2 * _MARGIN) * dpi))
    rgba = np.frombuffer(buf.getvalue(), dtype=np.uint8).reshape(ch, cw, 4)
    bg = rgba[0, 0]
    ys, xs = np.nonzero(np.any(rgba != bg, axis=-1))
    pad = int(round(_PAD * dpi))
    if len(ys):
        y0, y1 = max(0, ys.min() - pad), min(ch, ys.max() + 1 + pad)
        x0, x1 = max(0, xs.min() - pad), min(cw, xs.max() + 1 + pad)
        rgba = rgba[y0:y1, x0:x1]
    out = io.BytesIO()
    Image.fromarray(rgba[..., :3] if np.all(rgba[..., 3] == 255) else rgba).save(out, format="png")
    return out.getvalue()


def plane_of_incidence(model, theta_i: float, n: int = 361, cosine_weighted: bool = False):
    """BRDF luminance in the plane of incidence: V at polar angle ``theta_i`` (radians, azimuth 0),
    L swept over ``θ ∈ [−90°, 90°]`` (negative = the viewer's side). Returns ``(θ, value)``."""
    t = np.linspace(-np.pi / 2, np.pi / 2, n)
    L = spherical_direction(np.abs(t), np.where(t < 0, 0.0, np.pi))
    V = spherical_direction(theta_i, 0.0)
    N = np.array([0.0, 0.0, 1.0])
    value = luminance(model.fcos(N, L, V) if cosine_weighted else model.f(N, L, V))
    return t, value


def polar_lobes(models: dict, thetas_deg=(0, 30, 60, 80), cosine_weighted: bool = False, normalize=True):
    """One polar panel per incidence angle, one curve per model (label → (registry name, model))."""
    fig, axes = plt.subplots(1, len(thetas_deg), subplot_kw={"projection": "polar"},
                             figsize=(3.1 * len(thetas_deg), 3.2))
    for ax, td in zip(np.atleast_1d(axes), thetas_deg, strict=True):
        curves = {label: plane_of_incidence(m, np.radians(td), cosine_weighted=cosine_weighted)
                  for label, (_, m) in models.items()}
        for label, (t, v) in curves.items():
            peak = float(v.max()) or 1.0
            ax.plot(t, v / peak if normalize else v, label=label, color=model_color(models[label][0]), lw=1.3)
        ax.set_theta_zero_location("N")
        ax.set_thetamin(-90)
        ax.set_thetamax(90)
        ax.set_title(f"view at θᵢ = {td}°", pad=2)
        ax.annotate("", xy=(-np.radians(td), 1.0), xytext=(0, 0),
                    arrowprops=dict(arrowstyle="->", color="0.35", lw=1))
        ax.set_yticklabels([])
    np.atleast_1d(axes)[-1].legend(loc="upper left", bbox_to_anchor=(1.05, 1.0))
    what = "f·cosθ" if cosine_weighted else "f"
    scaled = "each curve scaled to its peak; " if normalize else ""
    fig.suptitle(f"Lobes in the plane of incidence ({what}, luminance, {scaled}arrow = viewer)", y=1.02)
    return fig


def lobe_3d(model, theta_i_deg: float = 45.0, title: str | None = None, n_theta: int = 48):
    """The cosine-weighted lobe as a 3D surface r(ω) = f(ω)·cosθ for a viewer at ``theta_i``.

    The directions are sampled in polar coordinates around the mirror direction R (``n_theta``
    angles from R, spaced quadratically so that a narrow lobe still gets many samples, times
    ``2 n_theta + 1`` azimuths around R), not around the normal; directions below the horizon have
    r = 0."""
    V = spherical_direction(np.radians(theta_i_deg), 0.0)
    R = np.array([-V[0], -V[1], V[2]])  # mirror of V about N = +z
    t1 = np.array([R[2], 0.0, -R[0]])  # ⟂ R in the plane of incidence
    t2 = np.cross(R, t1)
    a, ph = np.meshgrid(np.pi * np.linspace(0.0, 1.0, n_theta) ** 2, np.linspace(0, 2 * np.pi, 2 * n_theta + 1),
                        indexing="ij")
    L = (np.cos(a)[..., None] * R + np.sin(a)[..., None] * (np.cos(ph)[..., None] * t1
                                                                + np.sin(ph)[..., None] * t2))
    # 0 below the horizon whatever the model's gate (an ungated Phong/Blinn lobe would go on there)
    r = np.where(L[..., 2] > 0.0, np.maximum(luminance(model.fcos(np.array([0, 0, 1.0]), L, V)), 0.0), 0.0)
    r = r / (r.max() or 1.0)
    fig = plt.figure(figsize=(4.2, 3.6))
    ax = fig.add_subplot(projection="3d")
    P = (L * r[..., None]).transpose(2, 0, 1)
    ax.plot_surface(*P, facecolors=plt.cm.viridis(r), linewidth=0, antialiased=True, rstride=1, cstride=1,
                    shade=False)
    span = float(np.abs(P).max()) or 1.0
    tip = span * V
    ax.quiver(0, 0, 0, *tip, color="k", lw=1)  # towards the viewer
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z (normal)")
    # equal scale on the three axes (the lobe's true shape, the viewer arrow inside), each at least
    # 15 % of the largest so that a thin lobe keeps a readable axis
    pts = np.concatenate([P.reshape(3, -1), np.zeros((3, 1)), tip[:, None]], axis=1)
    lo, hi = pts.min(axis=1), pts.max(axis=1)
    mid, half = (lo + hi) / 2, np.maximum((hi - lo) / 2, 0.075 * span)
    for setter, m, h in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid, half, strict=True):
        setter(m - h, m + h)
    ax.set_box_aspect(tuple(half / half.max()))
    for axis, h in zip((ax.xaxis, ax.yaxis, ax.zaxis), half, strict=True):
        # a thin axis gets one tick (0): its range is readable from the equal scale of the others
        axis.set_major_locator(plt.MaxNLocator(3) if h > 0.3 * half.max() else plt.FixedLocator([0.0]))
    ax.set_title(title or f"{model.name}: f·cosθ lobe, viewer at {theta_i_deg:g}°")
    return fig


def half_diff_slice(model, n: int = 90, title: str | None = None):
    """log10 of the BRDF luminance over (θh, θd) at φd = 90°, as in Burley 2012's slice view."""
    from shadelab.analysis.merl import half_diff_to_dirs

    th, td = np.meshgrid(np.linspace(0, np.pi / 2, n), np.linspace(0, np.pi / 2, n), indexing="xy")
    L, V = half_diff_to_dirs(th, np.zeros_like(th), td, np.full_like(th, np.pi / 2))
    f = luminance(model.f(np.array([0, 0, 1.0]), L, V))
    fig, ax = plt.subplots(figsize=(3.6, 3.2))
    im = ax.imshow(np.log10(np.maximum(f, 1e-4)), origin="lower", extent=(0, 90, 0, 90), cmap="magma",
                   vmin=-4, aspect="equal")
    ax.set_xlabel("θh (degrees)")
    ax.set_ylabel("θd (degrees)")
    ax.set_title(title or f"{model.name}: log₁₀ f (sr⁻¹), φd = 90°")
    fig.colorbar(im, ax=ax, shrink=0.85, label="log₁₀ f")
    return fig


def albedo_curves(curves: dict, title="Directional albedo", per_panel: int = 9):
    """``curves``: label → (registry name, θ in radians, albedo). More than ``per_panel`` curves are
    split over side-by-side panels (in the given order) on one y scale, so that no panel carries more
    lines than a reader can tell apart."""
    items = list(curves.items())
    k = max(1, -(-len(items) // per_panel))
    fig, axes = plt.subplots(1, k, figsize=(5.2 * k, 3.2), sharey=True, squeeze=False)
    size = -(-len(items) // k)
    for i, ax in enumerate(axes[0]):
        for label, (name, t, a) in items[i * size:(i + 1) * size]:
            ax.plot(np.degrees(t), a, label=label, color=model_color(name), lw=1.3)
        ax.axhline(1.0, color="0.3", lw=0.8, ls="--")
        ax.set_xlabel("incidence θ (degrees)")
        ax.set_xlim(0, 90)
        ax.legend(loc="best", fontsize=7)
    axes[0][0].set_ylabel("albedo ρ(θ) (fraction reflected)")
    fig.suptitle(title)
    # fixed margins (inches; the report crops a figure to its content), as tight_layout gave them: it
    # measured every tick label, 0.05-0.1 s of the figure's 0.25 s (2026-12-22)
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=0.62 / w, right=1 - 0.22 / w, bottom=0.55 / h, top=1 - 0.43 / h, wspace=0.06)
    return fig


def lines(series: dict, xlabel: str, ylabel: str, title: str, logx=False, logy=False, colors: dict | None = None,
          styles: dict | None = None, figsize=(5.6, 3.4)):
    """Generic labelled line plot: ``series`` label → (x, y)."""
    fig, ax = plt.subplots(figsize=figsize)
    for label, (x, y) in series.items():
        kw = {}
        if colors and label in colors:
            kw["color"] = colors[label]
        if styles and label in styles:
            kw["ls"] = styles[label]
        ax.plot(x, y, label=label, lw=1.3, **kw)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    if logx:
        log_scale(ax, "x")
    if logy:
        log_scale(ax, "y")
    ax.legend(loc="center left", bbox_to_anchor=(1.02, 0.5))
    return fig


def faceted_lines(groups: dict, xlabel: str, ylabel: str, title: str, logx=False, logy=False,
                  styles: dict | None = None, per_row: int = 2):
    """Line plots in panels, one per group (``groups``: panel title → {label: (x, y)}), at most 8 lines a
    panel, each panel with its own distinct colours and legend, shared axes so the panels compare."""
    n = len(groups)
    rows = (n + per_row - 1) // per_row
    fig, axes = plt.subplots(rows, per_row, figsize=(5.2 * per_row, 3.2 * rows), sharex=True, sharey=True,
                             squeeze=False)
    colours = plt.get_cmap("tab10").colors
    for ax, (panel, series) in zip(axes.flat, groups.items(), strict=False):
        if len(series) > 8:
            raise ValueError(f"panel {panel!r} has {len(series)} lines; at most 8 stay readable")
        for i, (label, (x, y)) in enumerate(series.items()):
            ls = styles.get(label, "-") if styles else "-"
            ax.plot(x, y, label=label, lw=1.4, color=colours[i], ls=ls)
        ax.set_title(panel)
        ax.legend(loc="best", fontsize=7)
        if logx:
            log_scale(ax, "x")
        if logy:
            log_scale(ax, "y")
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel(xlabel)
    for ax in axes[:, 0]:
        ax.set_ylabel(ylabel)
    height = 3.2 * rows
    # fixed margins (the report crops a figure to its content; the suptitle takes 0.55 in): tight_layout
    # measured every axis's ticks, 0.33 s of the quick report for the cost-vs-n figure (2026-12-21)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.5 / height, top=1 - 0.55 / height, wspace=0.08,
                        hspace=0.22)
    fig.suptitle(title)
    return fig
