"""The kinematics report.html carries: exact tip poses on the grid of joint values its sliders step over.

The page interpolates nothing it shows as a number. A single tube pair's slider steps over a grid
of q (mm, each a 3-decimal value, as typed to ``simulate --q``); for each the tip pose from
:func:`mechanics.solve_q` and :func:`mechanics.shape` (eqs 7–13, the tip length included) is stored
as the float64 numbers ``simulate`` prints. A robot's tip is a product of rigid transforms of
per-segment planar tips (kinematics.py, frames); segment i's planar tip depends on its own q_i and,
through the transmission coupling (multisegment.md), on every later segment's q_k and on the
relative turn ψ = θ_i − θ_k. So segment i's table runs over q_i × Π_{k>i} (q_k × ψ), and the page
composes the 4×4 transforms in float64 exactly as :func:`kinematics.forward` does (z₀ and θ enter
only as rigid motions, which need no table).

Curvatures κ (1/mm) per notch are stored as float32 for drawing only: the page bends the tubes
and draws the centreline with them (l from eq 10), and shows no number derived from them.
"""

from __future__ import annotations

import itertools

import numpy as np

from cppr_fab.model import as_built, mechanics as mech
from cppr_fab.model.design import Resolved
from cppr_fab.model.robot import ResolvedRobot, pairs_at

#: steps of a single pair's q slider over the checks' range (0 and the design point are added)
PAIR_STEPS = 81
#: the most table rows any one robot segment may hold (sets the robot's q grid, see robot_grid)
ROBOT_ROWS = 8000


def q_grid(lo: float, hi: float, steps: int, extra=()) -> list[float]:
    """Sorted q values (mm) over [lo, hi] for a slider of about ``steps`` stops: the multiples of a
    round step (1, 2, 2.5 or 5 × 10^k mm, the nearest to an even split), both ends and ``extra`` (the design point), each rounded
    to 3 decimals (ends inward) and stored as the double of that text, so ``simulate --q`` given the
    page's text solves the very same q."""
    if hi <= lo:
        return [float(f"{lo:.3f}")]
    raw = (hi - lo) / max(steps - 1, 1)
    e = 10.0 ** np.floor(np.log10(raw))
    step = min((m * e for m in (1, 2, 2.5, 5, 10)), key=lambda v: abs(np.log(v / raw)))
    a, b = np.ceil(lo * 1000) / 1000, np.floor(hi * 1000) / 1000
    ticks = [k * step for k in range(int(np.ceil(a / step)), int(np.floor(b / step)) + 1)]
    ticks = [t for t in ticks if min(t - a, b - t) > step / 4 or t == 0.0]
    keep = [a, b] + ticks + [x for x in extra if a <= x <= b]
    return sorted({float(f"{x:.3f}") for x in keep})


def _display(state: mech.State) -> dict:
    return {"kappa": state.kappa.astype(np.float32)}


def segment_geometry(design, pairs: mech.NotchPairs) -> dict:
    """What the page needs to draw a segment: notch bases (design frame z, mm), h, c, lengths and
    γ_o (mm), from which it draws each notch's centreline length l = h / (1 − γ_o κ) (eq 10)."""
    return {"z_bases": [float(z) for z in design.notches.z_bases(design.base_length)],
            "h": [float(v) for v in pairs.h], "c": float(pairs.c), "base_length": float(design.base_length),
            "tip_length": float(design.tip_length), "n": int(pairs.n),
            "gamma_o": [float(v) for v in pairs.gamma_o]}


def pair_grid(resolved: Resolved, q_min: float, q_max: float, steps: int = PAIR_STEPS) -> dict:
    """The single pair's slider table: q (mm), tip x, z (mm, notch 1's base frame; the page adds
    base_length to show them in the base frame, as ``simulate`` prints them),
    tip angle (rad), and the drawing arrays (float32)."""
    d = resolved.design
    p, solve = as_built.model(d)  # the calibration block's robot as built, moving out (none: the paper's)
    qs = q_grid(q_min, q_max, steps, (0.0, resolved.q))
    st = solve(np.array(qs))
    sh = mech.shape(p, st, d.tip_length)
    return {"q": qs, "tip_x": sh.x[:, -1].tolist(), "tip_z": sh.z[:, -1].tolist(),
            "tip_theta": sh.theta[:, -1].tolist(), "geometry": segment_geometry(d, p), **_display(st)}


def _robot_axes(rr: ResolvedRobot) -> tuple[list[list[float]], int]:
    """Each segment's q stops and the number of θ stops over 360°, the finest such that segment 1's
    table (every q_k × ψ^(K−1) rows) stays ≤ ROBOT_ROWS: two segments get about 16 q stops each and
    15° steps (ψ = θ_i − θ_k lies on the same grid mod 360°); more segments get coarser grids."""
    K = rr.m
    for n_theta in (24, 12, 8, 6, 4):
        for stops in (16, 12, 8, 6, 4):
            axes = [q_grid(s.q_range[0], s.q_range[1], stops, (0.0,)) for s in rr.segments]
            if np.prod([len(a) for a in axes]) * n_theta ** (K - 1) <= ROBOT_ROWS:
                return axes, n_theta
    raise ValueError(f"a {K}-segment robot's slider tables do not fit {ROBOT_ROWS} rows")


def robot_grid(rr: ResolvedRobot) -> dict:
    """Every segment's table (module docstring). ``segments[i]["dims"]`` names the table's axes in
    order ("q1", then per later k "q<k>", "psi<i><k>"); rows are row-major over them. Per row: the
    planar tip x, z (mm), θ (rad) and the centreline arc length S (mm, kinematics.py)."""
    K = rr.m
    q_axes, n_theta = _robot_axes(rr)
    psi_deg = [360.0 * j / n_theta for j in range(n_theta)]
    out = []
    for i, seg in enumerate(rr.segments):
        d = seg.design
        dims, axes = [f"q{i + 1}"], [q_axes[i]]
        for k in range(i + 1, K):
            dims += [f"q{k + 1}", f"psi{i + 1}{k + 1}"]
            axes += [q_axes[k], psi_deg]
        rows = np.array(list(itertools.product(*axes)), float).reshape(-1, len(axes))
        m = rows.shape[0]
        q = np.zeros((m, K))
        theta = np.zeros((m, K))
        q[:, i] = rows[:, 0]
        for a, k in enumerate(range(i + 1, K)):
            q[:, k] = rows[:, 1 + 2 * a]
            theta[:, k] = -np.radians(rows[:, 2 + 2 * a])  # θ_i = 0, so ψ = θ_i − θ_k
        p = pairs_at(seg, i, theta, q)
        if seg.as_built is None:
            st = mech.solve_q(p, q[:, i])
        else:  # the segment as built, moving out (docs/as-built.md)
            p, st = as_built.segment_state(d, seg.as_built, p, q[:, i])
        sh = mech.shape(p, st, d.tip_length)
        arc = d.base_length + st.l.sum(axis=1) + p.n * p.c + d.tip_length
        out.append({"dims": dims, "axes": axes, "tip_x": sh.x[:, -1].tolist(), "tip_z": sh.z[:, -1].tolist(),
                    "tip_theta": sh.theta[:, -1].tolist(), "arc": arc.tolist(),
                    "geometry": segment_geometry(d, p), **_display(st)})
    z0 = rr.robot.z0_range
    return {"q_axes": q_axes, "theta_deg": psi_deg, "segments": out,
            "z0": [0.0] if z0 is None else q_grid(z0[0], z0[1], 21)}
