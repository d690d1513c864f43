"""Figures of a multi-segment robot: its workspace (paper Fig. 4 style) and a few joint poses.

Each figure is a 3-D view plus the side views x–z and y–z (and the top view x–y for the
workspace), rendered with matplotlib's object API (no pyplot state) to deterministic PNG bytes:
the same design gives the same files. Data comes from :mod:`cppr_fab.model.workspace` and
:mod:`cppr_fab.model.kinematics`.
"""

from __future__ import annotations

import numpy as np

from cppr_fab.model import kinematics as kin
from cppr_fab.model.robot import ResolvedRobot
from cppr_fab.model.workspace import Workspace
from cppr_fab.report import figures as plots
from cppr_fab.report.figure_scales import box_aspect, scale_note

DPI = plots.DPI
_RC = plots._RC  # the pair figures' style (report.figure_render), so the two cannot drift apart
_DOT_3D, _DOT_2D = (1.0 + 1.0) ** 2, (0.5 ** 0.5 + 1.0) ** 2  # marker areas, pt²
_POSE_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e")


def poses(rr: ResolvedRobot) -> kin.Joints:
    """Five illustrative joint sets: straight, each segment bent alone, both bent in one plane,
    and both bent with the distal segment turned by 90° (a non-planar pose)."""
    K = rr.m
    q = np.zeros((5, K))
    th = np.zeros((5, K))
    hi = np.array([s.q_range[1] for s in rr.segments])
    q[1, 0] = hi[0]
    q[2, -1] = hi[-1]
    q[3] = hi
    q[4] = hi
    th[4, 1:] = np.pi / 2
    return kin.joints(0.0, q, th)


_SUB = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")


def _sub(k: int) -> str:
    """k as subscript digits (q₁, θ₁₂)."""
    return str(k).translate(_SUB)


def pose_names(K: int) -> list[str]:
    """What each of :func:`poses`' five joint sets shows, for the legend."""
    turned = "segment 2" if K == 2 else f"segments 2–{K}"
    return ["straight", "segment 1 bent", f"segment {K} bent", "all bent, in one plane",
            f"all bent, {turned} turned 90°"]


def pose_label(j: kin.Joints, i: int, name: str | None = None) -> str:
    """Legend text of joint set i: its name, then every joint that is not zero, e.g.
    "segment 1 bent: q₁ = 1.95 mm" or "q₁ = 1.95 mm, θ₂ = 90°" (q in mm, θ in degrees, base
    translation z₀ in mm); "all joints 0" when none is."""
    parts = [f"z₀ = {j.z0[i]:.3g} mm"] if j.z0[i] != 0 else []
    for k in range(j.q.shape[1]):
        if j.q[i, k] != 0:
            parts.append(f"q{_sub(k + 1)} = {j.q[i, k]:.3g} mm")
        if j.theta[i, k] != 0:
            parts.append(f"θ{_sub(k + 1)} = {np.degrees(j.theta[i, k]):.3g}°")
    values = ", ".join(parts) if parts else "all joints 0"
    return f"{name}: {values}" if name else values


def _to_scale(ax, pts: np.ndarray) -> str:
    """Make a 3-D panel to scale (its box the points' ranges, mm; an axis under a tenth of the
    largest range stretched to a tenth) with few tick labels; returns the title's note on scale."""
    from matplotlib.ticker import MaxNLocator

    stretch = box_aspect(ax, pts, min_share=0.1)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):  # a narrow axis of the to-scale box holds few labels
        axis.set_major_locator(MaxNLocator(nbins=3, steps=[1, 2, 2.5, 5, 10]))
    return f"\n({scale_note(stretch)})"


def _equal(ax, pts: np.ndarray, dims: tuple[int, int]) -> None:
    a, b = dims
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    half = 0.55 * max(hi[a] - lo[a], hi[b] - lo[b], 1e-6)
    ca, cb = 0.5 * (lo[a] + hi[a]), 0.5 * (lo[b] + hi[b])
    ax.set_xlim(ca - half, ca + half)
    ax.set_ylim(cb - half, cb + half)
    ax.set_aspect("equal")


def workspace_png(rr: ResolvedRobot, w: Workspace) -> bytes:
    """3-D tip cloud with tip-direction arrows for a subset, plus the x–z, y–z and x–y views."""
    from matplotlib import rc_context
    from matplotlib.figure import Figure

    with rc_context(_RC):
        fig = Figure(figsize=(14.0, 4.2), dpi=DPI)
        t, d = w.tips, w.directions
        colour = np.degrees(np.arccos(np.clip(d[:, 2], -1, 1)))
        ax = plots.add_3d(fig, 1, 4, 1)
        # dots without an edge stroke, sized as the dots with the default 1 pt edge looked
        # ((√s + 1 pt)²): stroking every one of the 4 × 8 192 dots doubled their render time
        sc = ax.scatter(t[:, 0], t[:, 1], t[:, 2], c=colour, s=_DOT_3D, linewidths=0, cmap="viridis",
                        depthshade=False)
        k = slice(None, None, max(1, len(t) // 150))
        L = 0.08 * float(np.ptp(t[:, 2]) + np.ptp(t[:, 0]))
        ax.quiver(t[k, 0], t[k, 1], t[k, 2], d[k, 0], d[k, 1], d[k, 2], length=L, color="0.3", linewidth=0.4)
        ax.set_xlabel("x mm")
        ax.set_ylabel("y mm")
        ax.set_zlabel("z mm")
        plots.title_3d(ax, f"workspace: {len(t)} tip points" + _to_scale(ax, t))
        for i, (a, b, name) in enumerate(((0, 2, "x–z"), (1, 2, "y–z"), (0, 1, "x–y (top)"))):
            axs = fig.add_subplot(1, 4, i + 2)
            axs.scatter(t[:, a], t[:, b], c=colour, s=_DOT_2D, linewidths=0, cmap="viridis")
            axs.set_xlabel("xyz"[a] + " mm")
            axs.set_ylabel("xyz"[b] + " mm")
            axs.set_title(f"side view {name}" if i < 2 else name)
            _equal(axs, t, (a, b))
        plots._sparser_ticks(fig)  # as the pair's figures: 4–5 labels per axis, half the ticks to draw
        fig.colorbar(sc, ax=fig.axes[-1], label="tip angle from base z, deg")  # its default ticks: a finer key
        fig.subplots_adjust(left=0.03, right=0.97, wspace=0.35)
        return plots._png(fig)


def poses_png(rr: ResolvedRobot, joints: kin.Joints | None = None) -> bytes:
    """The robot's centreline in a few joint poses: 3-D and the x–z and y–z side views."""
    from matplotlib import rc_context
    from matplotlib.figure import Figure

    j = poses(rr) if joints is None else joints
    pose = kin.forward(rr, j)
    line = kin.centreline(rr, pose)
    names = pose_names(rr.m) if joints is None else [None] * j.m
    labels = [pose_label(j, i, names[i]) for i in range(j.m)]
    with rc_context(_RC):
        fig = Figure(figsize=(13.0, 5.0), dpi=DPI)
        ax = plots.add_3d(fig, 1, 3, 1)
        views = [fig.add_subplot(1, 3, 2), fig.add_subplot(1, 3, 3)]
        for i in range(j.m):
            c = _POSE_COLOURS[i % len(_POSE_COLOURS)]
            p = line[i]
            ax.plot(p[:, 0], p[:, 1], p[:, 2], color=c, linewidth=1.2, label=labels[i])
            for v, (a, b) in zip(views, ((0, 2), (1, 2))):
                v.plot(p[:, a], p[:, b], color=c, linewidth=1.2)
                v.plot(p[-1, a], p[-1, b], "o", color=c, markersize=3)
        ax.set_xlabel("x mm")
        ax.set_ylabel("y mm")
        ax.set_zlabel("z mm")
        allp = line.reshape(-1, 3)
        plots.title_3d(ax, "robot in joint poses (centreline)" + _to_scale(ax, allp))
        for v, (a, b), name in zip(views, ((0, 2), (1, 2)), ("x–z", "y–z")):
            v.set_xlabel("xyz"[a] + " mm")
            v.set_ylabel("xyz"[b] + " mm")
            v.set_title(f"side view {name}")
            _equal(v, allp, (a, b))
        fig.legend(loc="lower center", ncol=2 if j.m > 3 else 1, fontsize=7, frameon=False)
        fig.subplots_adjust(left=0.03, right=0.98, bottom=0.22, wspace=0.3)
        plots._sparser_ticks(fig)
        return plots._png(fig)
