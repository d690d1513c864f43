"""Report figures: data functions (pure numpy) and PNG renderers (matplotlib, Agg, imported lazily).

Every renderer returns the PNG as ``bytes`` and never touches a file or a display; the bytes are
the same run to run (:mod:`cppr_fab.report.figure_render`: sizes, rcParams, PNG settings).

Frames: figures use the model's planar frame (origin at notch 1's base, heading +z, κ > 0 toward
+x; x horizontal, z up) and, for the fabrication views, the design frame (z = 0 at the outer tube's
proximal end).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cppr_fab.model import as_built, mechanics as mech
from cppr_fab.checks import Sweep, sweep
from cppr_fab.checks.fabrication import laser_cut_pairs, laser_cut_strain, laser_cuts_radial_walls
from cppr_fab.model.design import Resolved
from cppr_fab.model.outline import inner_polygon, outer_polygon
from cppr_fab.model.section_polygons import notch_polygons
# _RC, _figure, _png, _sparser_ticks: also the other figure modules' and the tests' names, as before
from cppr_fab.report.figure_render import (DPI, SIZES, _RC, _figure, _png, _render,  # noqa: F401
                                           _sparser_ticks, add_3d, title_3d)
from cppr_fab.report.figure_scales import (box_aspect, notch_colours, q_norm, scale_note, section_limits,
                                          spread_labels, strain_top)
from cppr_fab.report.unwrapped import notch_pattern

__all__ = [
    "DPI", "SIZES", "ShapeCurves", "actuated_shapes", "shape_qs", "workspace_surface", "notch_pattern",
    "figure_shapes", "figure_workspace", "figure_strain", "figure_sections", "figure_pattern", "FIGURES",
    "render", "all_figures", "workspace_rows",
]

_ARC_POINTS = 25  # samples along each notch arc (drawing only)
_NAMED_NOTCHES = 20  # notches named one by one in legends and labels; more get a colour bar or every k-th label


# --------------------------------------------------------------------------- data


@dataclass(frozen=True)
class ShapeCurves:
    """Centrelines of the robot at several actuation values, in the planar model frame (mm, rad).

    q (k,); lines: k arrays (N, 2) of (x, z) through every notch arc and rigid part to the tip;
    bases (k, n, 2) notch-base positions; tips (k, 2); tip_theta (k,) headings from +z toward +x.
    """

    q: np.ndarray
    lines: tuple[np.ndarray, ...]
    bases: np.ndarray
    tips: np.ndarray
    tip_theta: np.ndarray


def _centrelines(state: mech.State, sh: mech.Shape, rows=slice(None)) -> tuple[np.ndarray, ...]:
    """The centreline (N, 2) of (x, z) of each selected row (``rows`` indexes the m equilibria):
    notch 1's base, then every notch arc (eq 9 in the notch's base frame, ``_ARC_POINTS`` samples)
    followed by the next notch base or the tip."""
    kappa, length = state.kappa[rows], state.l[rows]
    X, Z, theta = sh.x[rows], sh.z[rows], sh.theta[rows]
    m, n = kappa.shape
    t = np.linspace(0.0, 1.0, _ARC_POINTS)[None, None, :] * length[..., None]  # (m, n, P)
    kap = kappa[..., None]
    a = kap * t
    straight = np.abs(kappa * length)[..., None] < 1e-9
    safe = np.where(straight, 1.0, kap)
    u = np.where(straight, 0.5 * kap * t**2, (1 - np.cos(a)) / safe)
    w = np.where(straight, t, np.sin(a) / safe)
    th = theta[:, :n, None]
    x = X[:, :n, None] + u * np.cos(th) + w * np.sin(th)
    z = Z[:, :n, None] - u * np.sin(th) + w * np.cos(th)
    arcs = np.stack([x, z], axis=-1)  # (m, n, P, 2)
    ends = np.stack([X[:, 1:], Z[:, 1:]], axis=-1)[:, :, None, :]  # next base or tip
    body = np.concatenate([arcs, ends], axis=2).reshape(m, -1, 2)
    start = np.stack([X[:, :1], Z[:, :1]], axis=-1)
    return tuple(np.concatenate([start, body], axis=1))


def actuated_shapes(resolved: Resolved, qs) -> ShapeCurves:
    """The robot's centreline at each actuation value ``qs`` (mm): solve_q (as built), then eq 13 poses."""
    d = resolved.design
    p, solve = as_built.model(d)  # the design's calibration block, if any (Pass 1)
    q = np.atleast_1d(np.asarray(qs, dtype=float))
    state = solve(q)
    sh = mech.shape(p, state, d.tip_length)
    return ShapeCurves(q=q, lines=_centrelines(state, sh),
                       bases=np.stack([sh.x[:, :-1], sh.z[:, :-1]], axis=-1),
                       tips=np.column_stack([sh.x[:, -1], sh.z[:, -1]]), tip_theta=sh.theta[:, -1].copy())


def shape_qs(sw: Sweep, count: int = 9) -> np.ndarray:
    """Actuation values drawn in the shape figure: both range ends and the multiples of a round step
    (1, 2, 2.5 or 5 × 10^k mm, the finest giving at most ``count`` values; 0 among them) between them
    but not within a third of a step of an end, so no two shapes nearly coincide."""
    lo, hi = float(sw.q_lo), float(sw.q_hi)
    span = hi - lo
    if not span > 0:
        return np.unique([lo, hi])
    k0 = math.floor(math.log10(span)) - 2
    for step in (m * 10.0**k for k in range(k0, k0 + 4) for m in (1.0, 2.0, 2.5, 5.0)):
        inner = np.arange(math.ceil((lo + step / 3) / step), math.floor((hi - step / 3) / step) + 1) * step
        if inner.size + 2 <= count:
            break
    q = np.concatenate([[lo], np.round(inner, 12), [hi], [0.0] if lo < 0 < hi else []])  # 3 × 0.1 → 0.3
    return np.unique(q)


def workspace_surface(sw: Sweep, turns: int = 37, rows: int = 41) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The tip locus rotated about the base z axis (paper Fig. 4): X, Y, Z arrays (k, turns), mm.

    Rotating the planar robot by ψ about its base axis moves a point (x, z) to (x cos ψ, x sin ψ, z).
    The k ≤ ``rows`` rows are sweep samples spread evenly over the range, both ends included (a
    drawing needs no more: 200 rows of 73 facets cost 0.05 s to render and look the same).
    """
    psi = np.linspace(0.0, 2 * np.pi, turns)
    k = _rows(sw, rows)
    x, z = sw.shape.x[k, -1], sw.shape.z[k, -1]
    return x[:, None] * np.cos(psi)[None], x[:, None] * np.sin(psi)[None], np.repeat(z[:, None], turns, axis=1)


def _rows(sw: Sweep, rows: int) -> np.ndarray:
    return np.unique(np.linspace(0, sw.q.size - 1, min(rows, sw.q.size)).round().astype(int))


def workspace_rows(sw: Sweep, rows: int = 41) -> np.ndarray:
    """The actuation q (mm) of each row of :func:`workspace_surface` (its colour in the figure)."""
    return sw.q[_rows(sw, rows)]


# --------------------------------------------------------------------------- rendering


def _q_colours(q: np.ndarray, lo: float, hi: float):
    from matplotlib import colormaps

    cmap = colormaps["coolwarm"]
    neg, pos = max(-lo, 1e-12), max(hi, 1e-12)  # each side saturates at its own range end
    return [cmap(0.5 + 0.5 * (v / pos if v >= 0 else v / neg)) for v in q]


def _draw_shapes(fig, resolved: Resolved, sw: Sweep) -> None:
    d = resolved.design
    data = actuated_shapes(resolved, shape_qs(sw))
    ax = fig.add_subplot(1, 1, 1)
    cols = _q_colours(data.q, sw.q_lo, sw.q_hi)
    ax.plot([0, 0], [-d.base_length, 0], color="0.5", lw=3, solid_capstyle="butt", label="uncut base")
    for k, q in enumerate(data.q):
        line = data.lines[k]
        ax.plot(line[:, 0], line[:, 1], color=cols[k], lw=1.6 if q != 0 else 1.2, label=f"q = {q:.3g} mm")
        ax.plot(data.bases[k, :, 0], data.bases[k, :, 1], "o", ms=2.5, color=cols[k])
        ax.plot(*data.tips[k], marker="s", ms=3.5, color=cols[k])
    if resolved.curve is not None:  # last and on top, with a white edge: visible over the shape it matches
        from matplotlib import patheffects

        s = np.linspace(0.0, resolved.curve.length, 400)
        pd = resolved.curve.point(s)
        ax.plot(pd[:, 0], pd[:, 1], color="k", lw=1.3, ls=(0, (4, 2)), label="desired curve", zorder=6,
                path_effects=[patheffects.withStroke(linewidth=3.0, foreground="w")])
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    ax.set_title(f"{d.name}: actuated shapes, q = {sw.q_lo:.3g} … {sw.q_hi:.3g} mm\n"
                 "dots: notch bases, squares: tip; pushing (q < 0) keeps notch 1 straight")
    ax.legend(loc="best", fontsize=6.5, ncol=2)


def figure_shapes(resolved: Resolved, sw: Sweep | None = None) -> bytes:
    """(a) Centrelines over the actuation range, desired curve dashed, notch bases marked."""
    return _render("fig_shapes.png", _draw_shapes, resolved, sweep(resolved) if sw is None else sw)


def _draw_workspace(fig, resolved: Resolved, sw: Sweep) -> None:
    from matplotlib.cm import ScalarMappable
    from matplotlib.collections import LineCollection

    x, z, th = sw.shape.x[:, -1], sw.shape.z[:, -1], sw.shape.theta[:, -1]
    ax = fig.add_subplot(1, 3, 1)
    ax.plot(x, z, color="k", lw=1.0)
    idx = np.unique(np.linspace(0, x.size - 1, 15).round().astype(int))
    span = float(np.ptp(np.concatenate([x, z]))) or 1.0
    L = 0.06 * span
    cols = _q_colours(sw.q[idx], sw.q_lo, sw.q_hi)
    ax.quiver(x[idx], z[idx], L * np.sin(th[idx]), L * np.cos(th[idx]), color=cols, angles="xy",
              scale_units="xy", scale=1.0, width=0.006)
    # quiver does not grow the data limits: the arrow heads must be inside the axes too
    ax.update_datalim(np.column_stack([x[idx] + L * np.sin(th[idx]), z[idx] + L * np.cos(th[idx])]))
    k0 = sw.at(0.0)
    ax.plot(x[k0], z[k0], "ko", ms=3)
    mid = 0.5 * (x.min() + x.max())
    for k in (0, -1):  # each end's label beside it, toward the middle of the locus: inside the axes
        left = x[k] <= mid
        ax.annotate(f"q = {sw.q[k]:.3g} mm", (x[k], z[k]), xytext=(6 if left else -6, 0), textcoords="offset points",
                    ha="left" if left else "right", va="center", fontsize=7,
                    bbox={"boxstyle": "round,pad=0.15", "fc": "w", "ec": "none", "alpha": 0.8})
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    ax.set_title("planar tip workspace (arrows: tip heading)")
    ax2 = fig.add_subplot(1, 3, 2)
    step = max(1, sw.q.size // 40)
    lines = _centrelines(sw.state, sw.shape, slice(None, None, step))  # only the rows drawn
    rz = [np.column_stack([np.abs(ln[:, 0]), ln[:, 1]]) for ln in lines]
    ax2.add_collection(LineCollection(rz, colors="0.75", linewidths=0.5))  # one artist for all of them
    ax2.plot(np.abs(x), z, color="C3", lw=1.5, label="tip")
    lo, hi = section_limits(np.vstack(rz + [np.column_stack([np.abs(x), z])]))
    ax2.set_xlim(lo[0], hi[0])  # r ≥ 0: a distance; to scale, the box takes the data's shape
    ax2.set_ylim(lo[1], hi[1])
    ax2.set_aspect("equal", adjustable="box")
    ax2.set_xlabel("r = distance from the base axis (mm)")
    ax2.set_ylabel("z (mm)")
    ax2.set_title("r–z section of the volume swept by axial rotation")
    ax2.legend(loc="best")
    ax3 = add_3d(fig, 1, 3, 3)
    X, Y, Z = workspace_surface(sw)
    qk = workspace_rows(sw)
    cmap, norm = q_norm(sw.q_lo, sw.q_hi)
    # each facet coloured by its row's q through the colour map (an array, not a list of colours,
    # which matplotlib converts one by one: a sixth of this figure's time)
    surface = ax3.plot_surface(X, Y, Z, cmap=cmap, norm=norm, shade=False, linewidth=0, antialiased=False,
                               alpha=0.85, rstride=1, cstride=1)
    surface.set_array(np.repeat(qk[:-1], X.shape[1] - 1))  # facets row by row, each its first row's q
    ax3.plot(x, np.zeros_like(x), z, color="k", lw=1.0)
    ax3.set_xlabel("x (mm)")
    ax3.set_ylabel("y (mm)")
    ax3.set_zlabel("z (mm)")
    ax3.view_init(elev=20.0, azim=-60.0)
    stretch = box_aspect(ax3, np.column_stack([X.ravel(), Y.ravel(), Z.ravel()]), min_share=0.4)
    title_3d(ax3, f"tip workspace rotated about the base axis\n({scale_note(stretch)})")
    fig.colorbar(ScalarMappable(norm, cmap), ax=ax3, orientation="horizontal", shrink=0.6, pad=0.13, aspect=30,
                 label="surface colour: q (mm), push < 0 < pull")


def figure_workspace(resolved: Resolved, sw: Sweep | None = None) -> bytes:
    """(b) Tip workspace with heading arrows, and its sweep by axial rotation (r–z and 3D)."""
    return _render("fig_workspace.png", _draw_workspace, resolved, sweep(resolved) if sw is None else sw)


def _draw_strain(fig, resolved: Resolved, sw: Sweep) -> None:
    from matplotlib.cm import ScalarMappable
    from matplotlib.collections import LineCollection
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.lines import Line2D

    d = resolved.design
    ax = fig.add_subplot(1, 1, 1)
    fig.subplots_adjust(left=0.08, right=0.72)
    peak = sw.strain.max(axis=2)  # (m, n)
    n = peak.shape[1]
    colours = notch_colours(n)
    # every notch as one artist, coloured by notch; the colour bar is the key
    ax.add_collection(LineCollection(np.stack([np.broadcast_to(sw.q[:, None], peak.shape), 100 * peak],
                                              axis=-1).transpose(1, 0, 2), colors=colours, linewidths=1.2))
    laser = None
    if laser_cuts_radial_walls(d):  # what the rotary laser really makes differs from the flat-cut model
        laser = laser_cut_strain(laser_cut_pairs(d), sw.q).max(axis=1)
        ax.plot(sw.q, 100 * peak.max(axis=1), color="0.3", lw=1.2, ls=":", zorder=4, label="model (flat): max")
        ax.plot(sw.q, 100 * laser, color="k", lw=2.0, ls="-.", zorder=4, label="laser-cut: max\n(radial walls, C609)")
    data_max = max(float(peak.max()) if peak.size else 0.0, float(laser.max()) if laser is not None else 0.0)
    lims = sorted({d.outer.material.strain_max, d.inner.material.strain_max})
    top = strain_top(data_max, [d.strain_design, *lims])
    handles = []
    for v, c, ls, name in [*((v, "C3", "-", "ε_max") for v in lims), (d.strain_design, "C1", "--", "ε_FS")]:
        label = f"{name} = {100 * v:.3g} %"
        if v <= top:  # ε_FS last: drawn over ε_max when they coincide
            ax.axhline(100 * v, color=c, ls=ls, lw=1.4, zorder=3, label=label)
        else:  # named in the legend, not drawn: the curves keep the height of the plot
            handles.append(Line2D([], [], color=c, ls=ls, lw=1.4, label=label + " (above this scale)"))
    ax.axvline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel("q (mm): push < 0 < pull")
    ax.set_ylabel("peak edge strain (%)")
    ax.set_title(f"{d.name}: peak strain per notch over the actuation range")
    span = float(sw.q_hi - sw.q_lo) or 1.0
    room = 0.07 * span if n <= _NAMED_NOTCHES else 0.0  # beside each end: the notch numbers
    ax.set_xlim(sw.q_lo - room, sw.q_hi + room)
    ax.set_ylim(0.0, 100 * top)
    if n <= _NAMED_NOTCHES:  # each line's notch number at both of its ends, spread so none overlap
        box = ax.get_position()
        height_pt = box.height * fig.get_figheight() * 72.0
        gap = 100 * top * 8.0 / height_pt  # 8 pt between label centres: 6.5 pt text
        pad = 2.0 * (span + 2 * room) / (box.width * fig.get_figwidth() * 72.0)  # 2 pt in q (mm)
        leaders = []
        for k, (x, ha, dx) in enumerate(((sw.q[0], "right", -0.012), (sw.q[-1], "left", 0.012))):
            y = 100 * peak[-1 if k else 0]
            ys = spread_labels(y, gap, 0.5 * gap, 100 * top - 0.5 * gap)
            xt = x + dx * span
            for j in range(n):
                ax.text(xt, ys[j], str(j + 1), ha=ha, va="center", fontsize=6.5, color=colours[j], fontweight="bold")
                leaders.append(((xt - math.copysign(pad, dx), ys[j]), (x, y[j])))
        # each label's leader from 2 pt beside it to its line's end: straight segments, one artist
        # (an annotation's arrow per label was clipped against its text box: a third of this figure)
        ax.add_collection(LineCollection(leaders, colors=list(colours) * 2, linewidths=0.5), autolim=False)
    ax.legend(handles=ax.get_legend_handles_labels()[0] + handles, loc="upper left", bbox_to_anchor=(1.01, 1.0),
              fontsize=6.5)
    bar = fig.add_axes((0.80, 0.11, 0.02, 0.45))
    cb = fig.colorbar(ScalarMappable(BoundaryNorm(np.arange(0.5, n + 1.0), n), ListedColormap(colours)), cax=bar,
                      label="notch (1 = proximal)")  # one band per notch
    cb.set_ticks(sorted({*range(1, n + 1, max(1, -(-n // 10))), n}))


def figure_strain(resolved: Resolved, sw: Sweep | None = None) -> bytes:
    """(c) Peak edge strain of every notch against q, with the ε_FS and ε_max lines."""
    return _render("fig_strain.png", _draw_strain, resolved, sweep(resolved) if sw is None else sw)


def section_notches(resolved: Resolved) -> list[int]:
    """0-based notches drawn in the section figure: the first, the benchmark and the last."""
    n = resolved.design.notches.n
    return sorted({0, int(resolved.benchmark), n - 1})


def _rings_path(rings: list[np.ndarray], sx: float):
    from matplotlib.path import Path

    verts, codes = [], []
    for r in rings:
        v = np.column_stack([sx * r[:, 0], r[:, 1]])
        verts.append(np.vstack([v, v[:1]]))
        codes += [Path.MOVETO] + [Path.LINETO] * (len(v) - 1) + [Path.CLOSEPOLY]
    return Path(np.vstack(verts), codes)


def _draw_sections(fig, resolved: Resolved) -> None:
    from matplotlib.patches import PathPatch

    d = resolved.design
    p = mech.notch_pairs(d)
    js = section_notches(resolved)
    chord = min(d.chord_mm, d.outer.section.half_extent / 200)
    e_o = d.outer.section.half_extent
    for col, j in enumerate(js):
        row = d.notches.rows[j]
        # one scale for every panel: the y axis is shared and labelled once, at the left
        ax = fig.add_subplot(1, len(js), col + 1, sharey=fig.axes[0] if col else None)
        for tube, sec, g, phi, colour in (("outer", d.outer.section, row.g_outer, row.phi_outer, "C0"),
                                          ("inner", d.inner.section, row.g_inner, row.phi_inner, "C1")):
            sx = 1.0 if math.cos(phi) > 0 else -1.0  # own backbone (+x_own) → design ±x
            for ring in (outer_polygon(sec, chord), inner_polygon(sec, chord)):  # the uncut tube, faint
                closed = np.vstack([ring, ring[:1]])
                ax.plot(sx * closed[:, 0], closed[:, 1], color="0.6", lw=0.5, ls=":")
            rings = notch_polygons(sec, d.cut, g, chord)
            ax.add_patch(PathPatch(_rings_path(rings, sx), facecolor=colour, edgecolor="k", lw=0.6, alpha=0.55,
                                   label=f"{tube} ({'removed arc' if d.cut == 'radial' else 'g'} = {g:.3g} mm)"))
        ax.axvline(p.gamma_o[j], color="C0", ls="--", lw=1.0, label=f"γ_o = {p.gamma_o[j]:.3g} mm")
        ax.axvline(p.gamma_i[j], color="C1", ls="--", lw=1.0, label=f"γ_i = {p.gamma_i[j]:.3g} mm")
        ax.plot(0, 0, "k+", ms=8)
        ax.annotate("", xy=(p.gamma_i[j], -1.15 * e_o), xytext=(p.gamma_o[j], -1.15 * e_o),
                    arrowprops={"arrowstyle": "<->", "lw": 0.8})
        ax.text(0.5 * (p.gamma_o[j] + p.gamma_i[j]), -1.25 * e_o, f"d = {p.d[j]:.3g} mm", ha="center", va="top")
        ax.set_xlim(-1.3 * e_o, 1.3 * e_o)
        ax.set_ylim(-1.45 * e_o, 2.0 * e_o)  # headroom: the legend sits above the tubes (hexagon corners at 1.155 e)
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
        if col == 0:
            ax.set_ylabel("y (mm)")
        else:
            ax.tick_params(labelleft=False)
        tag = " (benchmark)" if j == resolved.benchmark else ""
        ax.set_title(f"notch {j + 1}{tag}: h = {row.h:.3g} mm, {d.cut} cut\ndashed: neutral axes")
        ax.legend(loc="upper center", fontsize=6, ncol=2)


def figure_sections(resolved: Resolved) -> bytes:
    """(d) Notched sections of both tubes to scale, concentric, with their neutral axes and d."""
    return _render("fig_sections.png", _draw_sections, resolved)


def _draw_pattern(fig, resolved: Resolved) -> None:
    from matplotlib.collections import PolyCollection
    from matplotlib.patches import Rectangle

    d = resolved.design
    n = d.notches.n
    stride = -(-n // _NAMED_NOTCHES)  # label notch 1, 1 + stride, … and the last
    axes = [fig.add_subplot(2, 1, 1)]
    axes.append(fig.add_subplot(2, 1, 2, sharex=axes[0]))
    for ax, tube, colour in zip(axes, ("outer", "inner"), ("C0", "C1")):
        pat = notch_pattern(resolved, tube)
        P = pat["perimeter"]
        ax.add_patch(Rectangle((pat["z0"], 0.0), pat["z1"] - pat["z0"], P, facecolor="0.93", edgecolor="k", lw=0.8))

        def rects(z, h, sc, arc, P=P):  # a cut's rectangle(s), split where it crosses s = 0
            lo, hi = sc - arc / 2, sc + arc / 2
            pieces = [(0.0, hi), (P + lo, P)] if lo < 0 else [(lo, P), (0.0, hi - P)] if hi > P else [(lo, hi)]
            return [((z, a), (z + h, a), (z + h, b), (z, b)) for a, b in pieces]

        cuts = []
        for j, z, h, sc, arc in pat["cuts"]:
            cuts += rects(z, h, sc, arc)
            if (j - 1) % stride == 0 or j == n:  # every number above the strip: one side for all
                ax.text(z + h / 2, 1.02 * P, str(j), ha="center", va="bottom", fontsize=6)
        ax.add_collection(PolyCollection(cuts, facecolor=colour, edgecolor="k", lw=0.4))  # one artist
        tx = [r for c in pat["transmission"] for r in rects(*c)]
        if tx:  # a robot segment's transmission pairs: lighter, one artist
            ax.add_collection(PolyCollection(tx, facecolor=colour, alpha=0.45, edgecolor=colour, lw=0.2))
        for frac in (0.25, 0.75):
            ax.axhline(frac * P, color="0.4", ls=":", lw=0.7)
        ax.set_ylim(-0.03 * P, 1.12 * P)
        ax.set_yticks([0, P / 4, P / 2, 3 * P / 4, P])
        ax.set_yticklabels(["0 (+x)", f"{P / 4:.3g} (+y)", f"{P / 2:.3g} (−x)", f"{3 * P / 4:.3g} (−y)",
                            f"{P:.3g}"])
        ax.set_ylabel("perimeter position (mm)")
        unwrap = f"π·OD = {P:.4g} mm" if (d.outer if tube == "outer" else d.inner).section.shape == "circle" \
            else f"perimeter {P:.4g} mm"
        more = f"; lighter: {len(pat['transmission']) // 2} transmission pairs at a_j, a_j + π" if tx else ""
        ax.set_title(f"{tube} tube unwrapped at its outer surface ({unwrap}); cuts centred at ψ = φ + π{more}")
    axes[0].tick_params(labelbottom=False)  # the shared z axis is labelled once, under the inner tube
    axes[1].set_xlabel("z along the tube (mm, design frame: 0 = outer tube base)")
    lo = min(0.0, -d.inner_extension)
    axes[0].set_xlim(lo - 2.0, d.outer_length + 2.0)


def figure_pattern(resolved: Resolved) -> bytes:
    """(e) The unwrapped notch pattern of each tube: axial position against perimeter position."""
    return _render("fig_pattern.png", _draw_pattern, resolved)


_RENDERERS = {
    "fig_shapes.png": lambda r, sw: figure_shapes(r, sw),
    "fig_workspace.png": lambda r, sw: figure_workspace(r, sw),
    "fig_strain.png": lambda r, sw: figure_strain(r, sw),
    "fig_sections.png": lambda r, sw: figure_sections(r),
    "fig_pattern.png": lambda r, sw: figure_pattern(r),
}
#: every report figure, in the report's order
FIGURES: tuple[str, ...] = tuple(_RENDERERS)


def render(resolved: Resolved, names=FIGURES, sw: Sweep | None = None) -> dict[str, bytes]:
    """The named figures (a subset of :data:`FIGURES`), name → PNG bytes, in the given order."""
    unknown = [n for n in names if n not in _RENDERERS]
    if unknown:
        raise ValueError(f"unknown figures {unknown}; known: {list(FIGURES)}")
    sw = sweep(resolved) if sw is None else sw
    return {name: _RENDERERS[name](resolved, sw) for name in names}


def all_figures(resolved: Resolved, sw: Sweep | None = None) -> dict[str, bytes]:
    """Every report figure, name → PNG bytes, in a fixed order."""
    return render(resolved, FIGURES, sw)

