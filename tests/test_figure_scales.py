"""The report figures show their data at a readable scale and with keys (issue 18 item 9).

fig_strain: coloured by notch with a colour bar keyed 1 … n, each line's number at its two ends
(none overlapping), the axes holding every curve within a stated margin. fig_workspace: the r–z
section's distance axis starts at 0, the 3-D surface's colour has a colour bar (q). The 3-D panels
(workspace, robot poses) are to scale: box aspect = the data's ranges. The robot poses' legend
reads "q₁ = 1.95 mm", naming each pose.
"""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from matplotlib.figure import Figure

from cppr_fab import checks
from cppr_fab.model import kinematics as kin
from cppr_fab.model.design import resolve
from cppr_fab.app.design_file import parse_design
from cppr_fab.app.robot_file import load_robot
from cppr_fab.model.robot import resolve_robot
from cppr_fab.report import figure_scales as scales
from cppr_fab.report import figures as plots
from cppr_fab.report import robot_figures as rf
from helpers import ROOT, template


def _drawn(draw, name, *args):
    with matplotlib.rc_context(plots._RC):
        fig = Figure(figsize=plots.SIZES[name], dpi=plots.DPI)
        draw(fig, *args)
    return fig


@pytest.fixture(scope="module", params=["table1_nitinol", "nitinol_radial_s_curve", "design6_square_s_shape"])
def design(request):
    r = resolve(parse_design(template(request.param)))
    return r, checks.sweep(r)


def test_strain_axes_hold_the_data_within_a_margin(design):
    r, sw = design
    f = _drawn(plots._draw_strain, "fig_strain.png", r, sw)
    ax, bar = f.axes
    peak = 100 * sw.strain.max(axis=2)  # %
    drawn = [peak.max()] + [line.get_ydata().max() for line in ax.lines if line.get_linestyle() == "-."]
    top = max(drawn) / 100  # the drawn curves' peak (laser-cut one included), a fraction
    lo, hi = ax.get_ylim()
    d = r.design
    # the limits within twice the peak are in view, the others off the scale (and named so)
    shown = [v for v in (d.strain_design, d.outer.material.strain_max, d.inner.material.strain_max) if v <= 2 * top]
    ref = max([top] + shown)
    assert lo == 0.0 and max(drawn) <= hi
    # 12 % headroom over what is in view, no more (rel 1e-9: the same few float operations)
    assert hi == pytest.approx(100 * 1.12 * ref, rel=1e-9)
    for v in (d.strain_design, d.outer.material.strain_max):
        named = [t.get_text() for t in ax.get_legend().get_texts() if "above this scale" in t.get_text()]
        assert (100 * v > hi) == any(f"{100 * v:.3g} %" in t for t in named)
    # q: the checked range plus the room beside each end for the notch numbers (7 % of the span)
    q0, q1 = ax.get_xlim()
    span = sw.q_hi - sw.q_lo
    assert q0 == pytest.approx(sw.q_lo - 0.07 * span) and q1 == pytest.approx(sw.q_hi + 0.07 * span)
    # the colour bar: one band per notch, its colours the lines'
    n = peak.shape[1]
    assert bar.get_ylabel() == "notch (1 = proximal)" and bar.get_ylim() == (0.5, n + 0.5)
    lines, _leaders = ax.collections  # the notches' curves, then the end labels' leaders
    assert np.allclose(lines.get_colors(), scales.notch_colours(n))
    assert np.allclose([seg[:, 1] for seg in lines.get_segments()], peak.T)


def test_strain_end_labels_name_each_line_and_do_not_overlap(design):
    r, sw = design
    f = _drawn(plots._draw_strain, "fig_strain.png", r, sw)
    ax = f.axes[0]
    peak = 100 * sw.strain.max(axis=2)
    n = peak.shape[1]
    labels = ax.texts
    assert len(labels) == 2 * n
    leaders = ax.collections[1]
    segments, colours = leaders.get_segments(), leaders.get_colors()
    assert len(segments) == 2 * n
    lo, hi = ax.get_ylim()
    for k, end in enumerate((0, -1)):
        side = labels[k * n:(k + 1) * n]
        assert [int(t.get_text()) for t in side] == list(range(1, n + 1))
        # each leader runs from beside its label, at the label's height, to its line's end, in the line's colour
        seg = np.array(segments[k * n:(k + 1) * n])  # (n, 2 points, (q, strain %))
        assert np.allclose(seg[:, 1, 1], peak[end]) and np.all(seg[:, 1, 0] == sw.q[end])
        assert np.allclose(seg[:, 0, 1], [t.get_position()[1] for t in side])
        gap = np.array([t.get_position()[0] for t in side]) - seg[:, 0, 0]  # label anchor - leader start
        assert np.all(gap * (1 if end else -1) > 0)  # the leader starts on the line's side of its label
        assert np.allclose(colours[k * n:(k + 1) * n], scales.notch_colours(n))
        ys = np.sort([t.get_position()[1] for t in side])
        px = ax.transData.transform(np.column_stack([np.zeros(n), ys]))[:, 1]
        assert np.all(np.diff(px) >= 8.0 * f.dpi / 72 - 1e-6)  # 8 pt apart (6.5 pt text)
        assert ys.min() >= lo and ys.max() <= hi
        for t, c in zip(side, scales.notch_colours(n)):
            assert np.allclose(matplotlib.colors.to_rgba(t.get_color()), c)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0, 10), min_size=1, max_size=25), st.floats(0.01, 0.5))
def test_spread_labels_keep_order_and_gap(y, gap):
    y = np.array(y)
    lo, hi = 0.0, 10.0 + 25 * gap  # room for all of them
    v = scales.spread_labels(y, gap, lo, hi)
    order = np.argsort(y, kind="stable")
    assert np.all(np.diff(v[order]) >= gap - 1e-9)  # same order, at least gap apart
    assert v.min() >= lo - 1e-9 and v.max() <= hi + 1e-9
    assert np.all(v >= y - 1e-9) or v.max() == pytest.approx(hi)  # only pushed up unless at the top
    spaced = np.arange(y.size) * 2 * gap  # already apart: left where they are
    assert np.allclose(scales.spread_labels(spaced, gap, lo, hi), spaced)


def test_workspace_section_starts_at_zero_and_the_surface_has_a_key(design):
    r, sw = design
    f = _drawn(plots._draw_workspace, "fig_workspace.png", r, sw)
    planar, section, surface, bar = f.axes
    assert section.get_xlim()[0] == 0.0
    (grey,) = section.collections
    pts = np.vstack(grey.get_segments() + [section.lines[0].get_xydata()])  # centrelines and the tip locus
    x0, x1 = section.get_xlim()
    z0, z1 = section.get_ylim()
    assert pts[:, 0].min() >= 0 and pts[:, 0].max() <= x1 and z0 <= pts[:, 1].min() and pts[:, 1].max() <= z1
    big = max(np.ptp(pts[:, 0]), np.ptp(pts[:, 1]))
    # a 5 % margin, no more
    assert x1 - pts[:, 0].max() == pytest.approx(0.05 * big) and z1 - pts[:, 1].max() == pytest.approx(0.05 * big)
    assert "q (mm)" in bar.get_xlabel()
    # the surface rows are coloured by their q with the bar's map
    cmap, qnorm = scales.q_norm(sw.q_lo, sw.q_hi)
    assert qnorm.vmin == sw.q_lo and qnorm.vmax == sw.q_hi
    (poly,) = [c for c in surface.collections if hasattr(c, "get_facecolor") and len(c.get_facecolor()) > 100]
    qs = plots.workspace_rows(sw)
    want = {tuple(np.round(cmap(qnorm(q))[:3], 6)) for q in qs}
    got = {tuple(np.round(c[:3], 6)) for c in poly.get_facecolor()}
    assert got <= want and len(got) >= 0.5 * len(qs)
    # the surface's box: its data's ranges, an axis under 0.4 of the largest stretched to 0.4 and said so
    X, Y, Z = plots.workspace_surface(sw)
    span = np.array([np.ptp(X), np.ptp(Y), np.ptp(Z)])
    shown = np.maximum(span, 0.4 * span.max())
    box = np.array(surface.get_box_aspect())
    assert np.allclose(box / box.max(), shown / shown.max(), rtol=1e-9)
    note = ", ".join(f"{a} stretched {f:.2g}×" for a, f in zip("xyz", shown / span) if f > 1) or "to scale"
    assert surface.get_title().endswith(f"({note})")


def test_a_flat_axis_is_named():
    ax, stretch = _box(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 20.0]]))
    assert stretch[1] == np.inf and scales.scale_note(stretch) == "y flat"
    assert ax.get_ylim()[1] - ax.get_ylim()[0] == pytest.approx(2.0)  # a tenth of the largest range, 20 mm


def _box(points):
    with matplotlib.rc_context(plots._RC):
        ax = Figure().add_subplot(projection="3d")
        stretch = scales.box_aspect(ax, points, min_share=0.1)
    return ax, stretch


@settings(max_examples=100, deadline=None)
@given(st.tuples(*[st.floats(0.5, 300)] * 3), st.tuples(*[st.floats(-100, 100)] * 3))
def test_3d_box_is_to_scale(ranges, offset):
    pts = np.array(offset) + np.array(ranges) * np.array([[0, 0, 0], [1, 1, 1], [0.5, 0.2, 0.9]])
    ax, stretch = _box(pts)
    r = np.array(ranges)
    shown = np.maximum(r, 0.1 * r.max())
    box = np.array(ax.get_box_aspect())
    assert np.allclose(box / box.max(), shown / shown.max(), rtol=1e-9)
    assert np.allclose(stretch, shown / r, rtol=1e-12)
    assert scales.scale_note(stretch) == (", ".join(f"{a} stretched {f:.2g}×" for a, f in zip("xyz", shown / r)
                                                    if f > 1) or "to scale")
    for get, lo, hi in zip((ax.get_xlim, ax.get_ylim, ax.get_zlim), pts.min(axis=0), pts.max(axis=0)):
        a, b = get()
        assert a <= lo + 1e-9 and hi - 1e-9 <= b


def test_robot_poses_are_to_scale_and_labelled_readably():
    rr = resolve_robot(load_robot(ROOT / "templates" / "sec5_two_segment_nitinol.json"))
    j = rf.poses(rr)
    line = kin.centreline(rr, kin.forward(rr, j)).reshape(-1, 3)
    ax, stretch = _box(line)
    assert np.all(stretch == 1.0)  # every axis of this robot's poses spans at least a tenth of the largest
    box = np.array(ax.get_box_aspect())
    assert np.allclose(box / box.max(), np.ptp(line, axis=0) / np.ptp(line, axis=0).max(), rtol=1e-9)
    labels = [rf.pose_label(j, i, name) for i, name in enumerate(rf.pose_names(rr.m))]
    hi = [s.q_range[1] for s in rr.segments]
    assert labels[0] == "straight: all joints 0"
    assert labels[1] == f"segment 1 bent: q₁ = {hi[0]:.3g} mm"
    assert labels[4] == f"all bent, segment 2 turned 90°: q₁ = {hi[0]:.3g} mm, q₂ = {hi[1]:.3g} mm, θ₂ = 90°"
    own = kin.joints([2.5, 0.0], [[0.0, -1.25], [0.0, 0.0]], [[np.radians(-45), 0.0], [0.0, 0.0]])
    assert rf.pose_label(own, 0) == "z₀ = 2.5 mm, θ₁ = -45°, q₂ = -1.25 mm"
    assert rf.pose_label(own, 1) == "all joints 0"
    png = rf.poses_png(rr)
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and png == rf.poses_png(rr)  # same bytes run to run
