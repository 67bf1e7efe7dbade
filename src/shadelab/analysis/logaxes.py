"""Log-scaled axes of the figures, their tick labels written as plain text (10³, 2×10⁻²).

Matplotlib labels a log axis in mathtext (``$\\mathdefault{10^{3}}$``): each label is parsed and laid
out as a formula, ≈ 0.1 s of a figure with four log axes (the fitted equivalences: 0.48 → 0.35 s,
2026-12-22, AMD EPYC). The same ticks get the same labels here, written with Unicode superscripts
and drawn as ordinary text. And its log locator gives the ticks of a decade beyond each end of the
axis, which Matplotlib makes (≈ 0.7 ms a tick) and does not draw: only those in view are made here
(the same pixels; the cost-vs-n figure's eight log axes 0.45 → 0.39 s).
"""

from __future__ import annotations

import re

import numpy as np
from matplotlib.ticker import LogFormatterSciNotation, LogLocator

__all__ = ["InViewLogLocator", "PlainLogFormatter", "log_scale", "plain"]

_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def plain(label: str) -> str:
    """A mathtext log-tick label as plain text: ``$\\mathdefault{2\\times10^{-2}}$`` → ``2×10⁻²``; any
    other label as it is."""
    m = re.fullmatch(r"\$\\mathdefault\{(.*)\}\$", label)
    if m is None:
        return label
    text = m.group(1).replace("\\times", "×")
    return re.sub(r"\^\{([-0-9]+)\}", lambda e: e.group(1).translate(_SUPERSCRIPT), text)


class PlainLogFormatter(LogFormatterSciNotation):
    """Matplotlib's log-axis formatter (the same ticks labelled), its labels as :func:`plain` text."""

    def __call__(self, x, pos=None):
        return plain(super().__call__(x, pos))


class InViewLogLocator(LogLocator):
    """Matplotlib's log locator, the ticks outside the axis's view left out."""

    def __call__(self):
        locs = np.asarray(super().__call__())
        lo, hi = sorted(self.axis.get_view_interval())
        return locs[(locs >= lo * (1 - 1e-9)) & (locs <= hi * (1 + 1e-9))]


def log_scale(ax, axis: str = "y") -> None:
    """Make ``axis`` ("x" or "y") of ``ax`` logarithmic, its ticks those of Matplotlib in view
    (:class:`InViewLogLocator`), labelled by :class:`PlainLogFormatter` (the minor ticks labelled where
    Matplotlib labels them: on an axis spanning few decades)."""
    if getattr(ax, f"get_{axis}scale")() != "log":  # once for axes sharing it (it resets their labels)
        getattr(ax, f"set_{axis}scale")("log")
    target = ax.xaxis if axis == "x" else ax.yaxis
    target.set_major_locator(InViewLogLocator())
    target.set_minor_locator(InViewLogLocator(subs="auto"))
    target.set_major_formatter(PlainLogFormatter())
    target.set_minor_formatter(PlainLogFormatter(labelOnlyBase=False))
