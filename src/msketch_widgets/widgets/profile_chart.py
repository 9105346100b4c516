"""The live z-score profile chart: ``core.profile``'s rows drawn as SVG in an HTML widget.

The same chart as ``msk.plot_profile`` (rows, ±1/±2 SD bands, groups, rows out of limits in
red), drawn as one SVG string because a matplotlib figure takes ~0.7 s to draw 59 rows here
and the chart redraws with the report after every edit (``benchmarks/bench_profile.py``).
Each row's marker is a ``<circle class="msk-profile-dot">`` carrying ``data-parameter``,
``data-set`` and ``data-z`` (so a page, or a test, can read it back); the selected row's
band is ``msk-profile-selected``, the limits ±k SD are dashed ``msk-profile-limit`` lines.
CSS class of the widget: ``msk-profile``.
"""
from __future__ import annotations

import html

import ipywidgets as W
import numpy as np

from ..core.profile import (BANDS, IN_COLOUR, OUT_COLOUR, groups_of, half_width, limit_z,
                            profile_table)

ROW_PX = 16          # px per row slot
LABEL_PX = 168       # px of the parameter names on the left
LABEL_CHARS = 27     # longer names are cut (the marker's tooltip has them whole)
PLOT_PX = 220        # px of the z axis
AXIS_PX = 28         # px below the rows for the z ticks


class ProfileChart(W.HTML):
    """``update(report, selected)`` draws ``report`` (``Model.report()``'s columns) with the
    row ``selected`` ((parameter, set) or None) marked; ``table`` is the last ``profile_table``
    drawn."""

    def __init__(self, height: int):
        super().__init__(layout=W.Layout(max_height=f"{int(height)}px", overflow="hidden auto",
                                         width="100%"))
        self.add_class("msk-profile")
        self.table = None

    def update(self, report, selected=None) -> None:
        self.table = table = profile_table(report)
        text = svg(table, selected, limit_z(report))
        if self.value != text:
            self.value = text


def svg(table, selected=None, k=float("nan")) -> str:
    """The chart of a ``profile_table`` as an SVG string (``selected``: (parameter, set);
    ``k``: the limits ±k SD drawn dashed, ``msk-profile-limit``, when finite)."""
    w = half_width(table)
    n_slots = int(table["y"].max()) + 1 if len(table) else 1
    width, height = LABEL_PX + PLOT_PX + 8, n_slots * ROW_PX + AXIS_PX

    def x(z):
        return LABEL_PX + PLOT_PX * (np.clip(z, -w, w) + w) / (2 * w)

    def y(slot):
        return (slot + 0.5) * ROW_PX

    out = [f"<svg xmlns='http://www.w3.org/2000/svg' width='{width}' height='{height}' "
           f"font-family='monospace' font-size='10'>"]
    bottom = n_slots * ROW_PX
    for half, colour in BANDS:
        out.append(f"<rect x='{x(-half):.1f}' y='0' width='{x(half) - x(-half):.1f}' "
                   f"height='{bottom}' fill='{colour}'/>")
    out.append(f"<line x1='{x(0):.1f}' y1='0' x2='{x(0):.1f}' y2='{bottom}' stroke='#555' "
               "stroke-width='0.8'/>")
    if np.isfinite(k):
        for side in (-k, k):
            out.append(f"<line class='msk-profile-limit' x1='{x(side):.1f}' y1='0' "
                       f"x2='{x(side):.1f}' y2='{bottom}' stroke='{OUT_COLOUR}' "
                       "stroke-width='0.8' stroke-dasharray='3 2'/>")
    for tick in range(-int(w), int(w) + 1):
        out.append(f"<text x='{x(tick):.1f}' y='{bottom + 12}' text-anchor='middle'>"
                   f"{f'{tick:+d}' if tick else '0'}</text>")
    out.append(f"<text x='{x(0):.1f}' y='{bottom + 24}' text-anchor='middle'>z (SD from the "
               "population mean)</text>")
    for s, f, header in groups_of(table):
        out.append(f"<text x='2' y='{y(header) + 3:.1f}' font-weight='bold'>"
                   f"{html.escape(f'{s} · {f}')}</text>")
    x0, row_x = x(0.0), x(table["z"].to_numpy(float)).tolist()
    key = None if selected is None else tuple(selected)
    for parameter, set_name, z, ok, slot, xz in zip(
            table["parameter"].tolist(), table["set"].tolist(), table["z"].tolist(),
            table["ok"].tolist(), table["y"].tolist(), row_x):
        name, where = html.escape(str(parameter)), html.escape(str(set_name))
        yc = y(slot)
        if (parameter, set_name) == key:
            out.append(f"<rect class='msk-profile-selected' x='0' y='{slot * ROW_PX}' "
                       f"width='{width}' height='{ROW_PX}' fill='none' stroke='#f0b400' "
                       "stroke-width='2'/>")
        out.append(f"<text x='{LABEL_PX - 4}' y='{yc + 3:.1f}' text-anchor='end' "
                   f"fill='{'#222' if ok else OUT_COLOUR}'>{name[:LABEL_CHARS]}</text>")
        if z == z:                    # not NaN: a stem and a marker
            out.append(f"<line x1='{x0:.1f}' y1='{yc:.1f}' x2='{xz:.1f}' y2='{yc:.1f}' "
                       "stroke='#8a8a8a'/>")
            out.append(f"<circle class='msk-profile-dot' cx='{xz:.1f}' cy='{yc:.1f}' r='3.5' "
                       f"fill='{IN_COLOUR if ok else OUT_COLOUR}' data-parameter='{name}' "
                       f"data-set='{where}' data-z='{z:.4f}'><title>{name} ({where}): z "
                       f"{z:+.2f}</title></circle>")
    out.append("</svg>")
    return "".join(out)
