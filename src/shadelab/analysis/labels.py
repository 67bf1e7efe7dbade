"""Labels of scatter plots that do not collide (the analysis figures: Pareto fronts, error against cost)."""

from __future__ import annotations

#: ``arrowprops`` of a label: a thin grey leader line from the label to its point
LEADER = {"arrowstyle": "-", "lw": 0.4, "color": "0.55", "shrinkA": 0, "shrinkB": 2}

#: label positions tried in turn (points from the marker): right-above, right-below, left-above, left-below,
#: then further out
_OFFSETS = [(4, 3), (4, -9), (-4, 3), (-4, -9), (4, 11), (4, -17), (-4, 11), (-4, -17), (10, 19), (10, -25)]


def place_labels(fig, ax, texts) -> None:
    """Move each annotation to the first of :data:`_OFFSETS` where its box overlaps no label placed
    before it (a greedy placement, left to right), so that no two labels collide. Call it after the
    figure's layout (its axes in their final place); it measures the labels without drawing the figure."""
    renderer = fig.canvas.get_renderer()
    frame = ax.get_window_extent(renderer)
    placed = []
    for t in sorted(texts, key=lambda t: t.xy[0]):
        for dx, dy in _OFFSETS:
            t.set_position((dx, dy))
            t.set_horizontalalignment("left" if dx > 0 else "right")
            box = t.get_window_extent(renderer).expanded(1.05, 1.15)
            inside = frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and box.y1 <= frame.y1
            if inside and not any(box.overlaps(b) for b in placed):
                break
        placed.append(t.get_window_extent(renderer))
