"""The report's document model: sections of blocks (headings, text, figures, tables), the context the
stages share, and the table-cell format."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class Block:
    kind: str  # heading | text | figure | table
    text: str = ""
    caption: str = ""
    src: str = ""
    columns: list = field(default_factory=list)
    rows: list = field(default_factory=list)
    css: str = ""  # "render" for images shown at a fixed width


@dataclass
class Section:
    key: str
    title: str
    intro: str = ""
    blocks: list[Block] = field(default_factory=list)


class Context:
    """What every stage shares: the scene, the output folder, the quick flag and cached results."""

    def __init__(self, scene, folder: Path, quick: bool):
        self.scene = scene
        self.folder = folder
        self.quick = quick
        self.images = folder / "images"
        self.images.mkdir(parents=True, exist_ok=True)
        self.cache: dict = {}
        #: ``from_side(key)``: the cache value ``key`` computed by the report's second process
        #: (:mod:`shadelab.surfaces.report.side`), or None: compute it here
        self.from_side = lambda key: None
        self.width = 200 if quick else scene.width
        self.height = int(round(self.width * scene.height / scene.width))

    def figure(self, section: Section, name: str, png: bytes, caption: str) -> None:
        path = self.images / f"{section.key}-{name}.png"
        path.write_bytes(png)
        section.blocks.append(Block("figure", caption=caption, src=f"images/{path.name}"))

    def image(self, section: Section, name: str, hdr, caption: str) -> None:
        from shadelab.render import save_image

        path = self.images / f"{section.key}-{name}.png"
        save_image(path, hdr, tonemap=self.scene.tonemap, exposure=self.scene.exposure)
        section.blocks.append(Block("figure", caption=caption, src=f"images/{path.name}", css="render"))

    def heatmap(self, section: Section, name: str, rgb_uint8, caption: str) -> None:
        from shadelab.render import write_png

        path = self.images / f"{section.key}-{name}.png"
        write_png(path, rgb_uint8)
        section.blocks.append(Block("figure", caption=caption, src=f"images/{path.name}", css="render"))


def fmt(v, digits: int = 4) -> str:
    """A table cell: numbers with ``digits`` significant digits, integers as integers."""
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return f"{int(v):,}"
    if isinstance(v, (float, np.floating)):
        if not np.isfinite(v):
            return "∞" if v > 0 else ("−∞" if v < 0 else "n/a")
        if v == 0:
            return "0"
        if abs(v) >= 1e5 or abs(v) < 1e-3:
            return f"{v:.{digits - 1}e}"
        return f"{v:.{digits}g}"
    return str(v)


def table(section: Section, caption: str, columns, rows, *, wrap: bool = False) -> None:
    """A table; a cell given as ``link(text, anchor)`` links to a block of the report (a code block).
    ``wrap``: text columns wrap and align left (tables of prose: formulas, citations)."""
    section.blocks.append(Block("table", caption=caption, columns=list(columns), css="wrap" if wrap else "",
                                rows=[[v if isinstance(v, dict) else fmt(v) for v in row] for row in rows]))


def link(text: str, anchor: str) -> dict:
    return {"text": text, "href": anchor}


def code(section: Section, anchor: str, caption: str, text: str) -> None:
    """A block of source code (an emitted form, a formula in full), reachable at ``#anchor``."""
    section.blocks.append(Block("code", caption=caption, src=anchor, text=text))
