"""Pictures of the parts: each tube's mesh and the assembled pair, rendered in 3-D with matplotlib.

One PNG, ``fig_parts.png``: three panels stacked, the outer tube, the inner tube and the assembly,
each seen from the −y side a little from above and from the base, so the notches show as gaps in
the top and bottom silhouettes and the centreline ridges (outer tube, plane x = 0) face the
viewer. Plot axes: horizontal = tube axis z, depth = y, up = x (the notch direction), all in the
design frame, mm, with equal scales.

The pictures are drawn from the print meshes themselves while they are small enough
(:data:`PICTURE_MAX_TRIANGLES`), else from meshes built again at a coarse chord error
(:data:`PICTURE_CHORD_WALLS` of the thinnest wall instead of the print files' fine one): the same
notches, cuts and ridges with a few thousand triangles, which keeps the render to a fraction of a
second. The view is orthographic: faces turned toward the viewer, painted far to near (the tubes'
far halves outside in, then their near halves inside out, :func:`nested_layers`), shaded flat
by a fixed light (Lambert, with an ambient floor), on a 2-D matplotlib axes with equal scales (the
3-D axes cannot give a 20:1 part the figure's width). Bytes are deterministic as the report
figures are (:mod:`cppr_fab.report.figures`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from cppr_fab.model.values import Design
from cppr_fab.report import figures as plots

__all__ = ["FIGURE", "PICTURE_CHORD_WALLS", "PICTURE_MAX_TRIANGLES", "figure_parts", "nested_layers",
           "picture_meshes", "project", "shade"]

FIGURE = "fig_parts.png"
#: Chord error of the picture meshes as a share of the thinnest wall: below the meshes' own
#: chord_mm < wall/4 rule, and coarse enough for a picture (a 10 mm tube gets ~11 facets).
PICTURE_CHORD_WALLS = 0.2
#: Most triangles (both tubes) the picture draws from the print meshes as they are: ~3 µs each
#: to project and draw (82 000 in 0.24 s), so at most ~0.35 s.
PICTURE_MAX_TRIANGLES = 120_000
#: The viewer's direction, plot coordinates (tube axis, depth y, up x): from the −y side, 20°
#: above and 15° toward the tip, so the cut faces and the ridges' ends show.
_EYE = np.array([np.sin(np.radians(15)) * np.cos(np.radians(20)), -np.cos(np.radians(15)) * np.cos(np.radians(20)),
                 np.sin(np.radians(20))])
_LIGHT = np.array([-0.3, -0.7, 0.65])  # from the viewer's side, above and from the base
_AMBIENT = 0.4
_COLOURS = {"outer": np.array([0.35, 0.62, 0.95]), "inner": np.array([1.0, 0.68, 0.30])}
_SIZE = (13.0, 6.0)


def picture_meshes(design: Design, built=None):
    """The meshes the picture draws, both tubes in the design frame (mm).

    ``built``: the print meshes the build already made (anything with ``outer``/``inner`` meshes).
    While they have at most :data:`PICTURE_MAX_TRIANGLES` triangles together they are drawn
    themselves (the picture is then of the very triangles in the print files); otherwise, or with
    ``built`` None, both tubes are built again at the coarse chord error of
    :data:`PICTURE_CHORD_WALLS`. Drawing 82 000 triangles costs less than rebuilding a robot
    segment's 204 transmission cuts a second time; a 500-notch tube's million does not.
    """
    if built is not None and len(built.outer.faces) + len(built.inner.faces) <= PICTURE_MAX_TRIANGLES:
        return built
    from cppr_fab.fabrication.meshes import build_meshes

    chord = PICTURE_CHORD_WALLS * min(design.outer.wall, design.inner.wall)
    return build_meshes(replace(design, chord_mm=max(chord, design.chord_mm)))


def shade(triangles: np.ndarray, colour: np.ndarray) -> np.ndarray:
    """RGB face colours (m, 3) of triangles (m, 3, 3) lit by the fixed light (flat Lambert)."""
    n = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    length = np.linalg.norm(n, axis=1)
    n = np.divide(n, length[:, None], out=np.zeros_like(n), where=length[:, None] > 0)
    light = _LIGHT / np.linalg.norm(_LIGHT)
    k = _AMBIENT + (1 - _AMBIENT) * np.clip(n @ light, 0.0, 1.0)
    return np.clip(k[:, None] * colour[None, :], 0.0, 1.0)


def _plot_coords(v: np.ndarray) -> np.ndarray:
    """Design (x, y, z) → plot (z, y, x): the tube axis horizontal, the notch direction up."""
    return v[..., [2, 1, 0]]


def _unit_eye() -> np.ndarray:
    return _EYE / np.linalg.norm(_EYE)


def nested_layers(parts: list[np.ndarray]) -> np.ndarray:
    """Painting layer of each triangle of concentric tubes, plot coordinates, outermost tube first.

    The plane through the tube axis (plot x, at y = up = 0) square to the view splits every ray:
    along a ray toward the viewer the distance in front of that plane only grows, so a face wholly
    in front of it is nearer than one behind it wherever both cover a pixel. In front of it the
    distance from the axis grows toward the viewer too, so there an outer tube's material (r ≥ its
    bore) is nearer than an inner one's; behind it, the reverse. For k tubes the layers are therefore the far halves outermost to innermost
    (0 … k−1), then the near halves innermost to outermost (k … 2k−1): exact whatever a triangle's
    length, where a mean depth misorders the long slivers of a boolean's output. A face is put on
    the side of its centroid.
    """
    e = _unit_eye().copy()
    e[0] = 0.0  # the axial part moves along the axis, not toward it
    k = len(parts)
    layers = []
    for i, t in enumerate(parts):
        near = t.mean(axis=1) @ e > 0
        layers.append(np.where(near, 2 * k - 1 - i, i))
    return np.concatenate(layers) if layers else np.zeros(0, dtype=int)


def project(triangles: np.ndarray,
            layers: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Orthographic view of plot-coordinate triangles (m, 3, 3) from :data:`_EYE`.

    Returns the screen triangles (k, 3, 2) of the faces turned toward the viewer (a closed mesh's
    back faces are hidden behind its front ones), in painting order, and those faces' indices into
    ``triangles`` and depths. The order is far to near by mean depth, within each of the
    ``layers`` (one integer per triangle, painted in increasing order; e.g. :func:`nested_layers`).
    """
    e = _unit_eye()
    right = np.cross([0.0, 0.0, 1.0], e)
    right /= np.linalg.norm(right)
    up = np.cross(e, right)
    n = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    front = np.flatnonzero(n @ e > 0)
    depth = (triangles[front] @ e).mean(axis=1)
    rank = np.lexsort((depth, np.zeros(len(front)) if layers is None else layers[front]))
    order = front[rank]
    screen = np.stack([triangles[order] @ right, triangles[order] @ up], axis=-1)
    return screen, order, depth[rank]


def _panel(ax, parts, title: str, xlim, ylim) -> None:
    from matplotlib.collections import TriMesh
    from matplotlib.tri import Triangulation

    tris, cols = [], []
    for name, mesh in parts:
        t = _plot_coords(np.asarray(mesh.vertices, dtype=np.float64)[np.asarray(mesh.faces)])
        tris.append(t)
        cols.append(shade(t, _COLOURS[name]))
    tri, col = np.concatenate(tris), np.concatenate(cols)
    screen, order, _ = project(tri, nested_layers(tris))  # parts are listed outermost first
    # One Gouraud-triangle artist, each triangle's three corners in its own flat colour: Agg draws
    # them in one call, in order (far to near), each dilated by half a pixel so no anti-aliasing
    # seam shows between neighbours. A PolyCollection of the same faces made one Path per triangle
    # and took 2.5x as long on a robot segment's 38 000 faces.
    k = len(screen)
    xy = screen.reshape(-1, 2)
    rgba = np.ones((3 * k, 4))
    rgba[:, :3] = np.repeat(col[order], 3, axis=0)
    faces = TriMesh(Triangulation(xy[:, 0], xy[:, 1], np.arange(3 * k).reshape(k, 3)))
    faces.set_facecolor(rgba)
    ax.add_collection(faces, autolim=False)  # the limits are set below, for all panels alike
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.set_title(title, loc="left")


def figure_parts(design: Design, meshes=None) -> bytes:
    """PNG of the outer tube, the inner tube and the assembly (see the module docstring).

    ``meshes``: the built tubes in the design frame (anything with ``outer``/``inner`` meshes having
    ``vertices`` and ``faces``), drawn as :func:`picture_meshes` decides; None builds them.
    """
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    meshes = picture_meshes(design, meshes)
    every = np.concatenate([_plot_coords(np.asarray(m.vertices, dtype=np.float64)[np.asarray(m.faces)])
                            for m in (meshes.outer, meshes.inner)])
    screen, _, _ = project(every)
    lo, hi = screen.reshape(-1, 2).min(axis=0), screen.reshape(-1, 2).max(axis=0)
    pad = 0.01 * (hi[0] - lo[0])
    xlim, ylim = (lo[0] - pad, hi[0] + pad), (lo[1] - pad, hi[1] + pad)
    n = design.notches.n if design.notches is not None else 0
    ridges = "with centreline ridges at the notch bases and the tip" if design.ridges.enabled else "no ridges"
    with matplotlib.rc_context(plots._RC):
        fig = Figure(figsize=_SIZE, dpi=plots.DPI)
        FigureCanvasAgg(fig)
        panels = [
            ([("outer", meshes.outer)], f"outer tube: OD {design.outer.od:g} mm, {design.outer_length:.4g} mm long, "
                                        f"{n} notches, {ridges}"),
            ([("inner", meshes.inner)], f"inner tube: OD {design.inner.od:g} mm, {design.inner_length:.4g} mm long "
                                        f"({design.inner_extension:g} mm beyond the outer tube's base)"),
            ([("outer", meshes.outer), ("inner", meshes.inner)], "assembly: tips flush, notches on opposite sides"),
        ]
        for k, (parts, title) in enumerate(panels):
            _panel(fig.add_subplot(3, 1, k + 1), parts, title, xlim, ylim)
        fig.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=0.95, hspace=0.25)
        return plots._png(fig)
