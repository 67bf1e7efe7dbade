"""Labels of scatter plots that do not collide (the analysis figures: Pareto fronts, error against cost)."""

from __future__ import annotations

#: ``arrowprops`` of a label: a thin grey leader line from the label to its point
LEADER = {"arrowstyle": "-", "lw": 0.4, "color": "0.55", "shrinkA": 0, "shrinkB": 2}

#: label positions tried in turn (points from the marker): right-above, right-below, left-above, left-below,
#: then further out
_OFFSETS = [(4, 3), (4, -9), (-4, 3), (-4, -9), (4, 11), (4, -17), (-4, 11), (-4, -17), (10, 19), (10, -25)]

#: the half-size of a labelled point's marker that labels keep clear of (points; a marker of size 30)
_MARKER_RADIUS = 2.5


def place_labels(fig, ax, texts) -> None:
    """Move each annotation (of a data point of ``ax``) to the first of :data:`_OFFSETS` where its box
    overlaps neither a label placed before it (a greedy placement, left to right) nor a labelled point's
    marker, so that no two labels collide and none hides a marker. Call it after the figure's layout
    (its axes in their final place); it measures the labels without drawing the figure.

    A label's box is its text's: an annotation's own extent adds its leader line, whose path it clips
    against the text at every call (0.2–0.4 s of the 19 labels of the xⁿ front, 2026-12-21); the leaders
    are short and thin."""
    from matplotlib.text import Text
    from matplotlib.transforms import Bbox

    renderer = fig.canvas.get_renderer()
    frame = ax.get_window_extent(renderer)
    r = renderer.points_to_pixels(_MARKER_RADIUS)
    placed = [Bbox.from_extents(x - r, y - r, x + r, y + r) for x, y in (ax.transData.transform(t.xy) for t in texts)]
    for t in sorted(texts, key=lambda t: t.xy[0]):
        t.update_positions(renderer)  # the label's transform after the layout
        for dx, dy in _OFFSETS:
            t.set_position((dx, dy))
            t.set_horizontalalignment("left" if dx > 0 else "right")
            extent = Text.get_window_extent(t, renderer)
            box = extent.expanded(1.05, 1.15)
            inside = frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and box.y1 <= frame.y1
            if inside and not any(box.overlaps(b) for b in placed):
                break
        placed.append(extent)
