"""How the report's figures are rendered: sizes, style, layout helpers and deterministic PNG bytes.

The bytes are the same run to run: a fixed figure size and dpi (:data:`SIZES`), fixed rcParams
(font, hash salt), the Agg canvas on a bare :class:`matplotlib.figure.Figure` (no pyplot state), and
no "Software" text chunk in the PNG (matplotlib writes no date into PNGs; ``metadata={"Software":
None}`` drops the version string, so an upgrade does not change the bytes either). matplotlib is
imported inside the functions: a build without figures never loads it.
"""

from __future__ import annotations

import io

__all__ = ["DPI", "SIZES", "add_3d", "title_3d"]

DPI = 100
#: figure name → (width, height) in inches; pixels are these times DPI
SIZES: dict[str, tuple[float, float]] = {
    "fig_shapes.png": (8.0, 7.0),
    "fig_workspace.png": (13.0, 5.0),
    "fig_strain.png": (8.0, 5.0),
    "fig_sections.png": (12.0, 4.5),
    "fig_pattern.png": (11.0, 6.0),
}
_RC = {
    "font.family": "DejaVu Sans",
    "font.size": 8.0,
    "axes.titlesize": 9.0,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.titley": 1.0,  # see the note below
    "text.hinting": "no_hinting",  # see the note below
    "svg.hashsalt": "cppr-fab",
    "path.simplify": False,
    "figure.dpi": DPI,
    "savefig.dpi": DPI,
    "savefig.facecolor": "white",
    "figure.facecolor": "white",
}
# "axes.titley": a 2-D panel's title sits at the top of its axes, where matplotlib's automatic
# placement puts it too when no tick labels are on top, without measuring every tick label of the
# panel a second time (a tenth of the render time); 3-D panels keep the automatic placement
# (:func:`title_3d`), which lifts their titles over the box's upper tick labels.
# "text.hinting": glyphs as the font draws them, not fitted to the pixel grid by FreeType's hinter
# (matplotlib 3.11 lays out and renders every glyph of every text on its own, and hinting each was
# a seventh of the figures' render time); at these 6.5–9 pt and 100 dpi the text reads the same.


def _figure(name: str):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=SIZES[name], dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def add_3d(fig, *grid):
    """A 3-D subplot at ``grid`` (as ``Figure.add_subplot`` takes it) whose title matplotlib places
    (see the note under :data:`_RC`); title it with :func:`title_3d`."""
    import matplotlib

    with matplotlib.rc_context({"axes.titley": None}):
        return fig.add_subplot(*grid, projection="3d")


def title_3d(ax, text: str) -> None:
    """Title a 3-D panel of :func:`add_3d` (a title set where ``axes.titley`` is fixed stays put)."""
    import matplotlib

    with matplotlib.rc_context({"axes.titley": None}):
        ax.set_title(text)


def _png(fig) -> bytes:
    """PNG bytes at :data:`DPI`, no "Software" chunk; zlib level 3, not PIL's 6: a third less
    encoding time (~8 of ~25 ms on a 1300 × 500 figure) for 2–5 % larger files."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None}, pil_kwargs={"compress_level": 3})
    return buf.getvalue()


def _sparser_ticks(fig) -> None:
    """At most 5 labelled ticks per automatic axis (matplotlib's default makes up to 10).

    Ticks are the costliest artists in these figures (each has lines, a label and a grid line):
    this cuts a sixth of the render time, and 4–5 labels still read every axis in mm.
    """
    from matplotlib.ticker import AutoLocator, MaxNLocator

    for ax in fig.axes:
        for axis in (getattr(ax, f"{k}axis", None) for k in "xyz"):
            if axis is not None and type(axis.get_major_locator()) is AutoLocator:
                axis.set_major_locator(MaxNLocator(nbins=4, steps=[1, 2, 2.5, 5, 10]))


def _render(name: str, draw, *args) -> bytes:
    import matplotlib

    with matplotlib.rc_context(_RC):
        fig = _figure(name)
        draw(fig, *args)
        _sparser_ticks(fig)
        return _png(fig)
