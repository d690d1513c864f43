"""Inverse kinematics (multisegment.md, IK): joints that reach a tip position (and direction).

* One segment, tip angle: the planar tip angle is monotone in q over the actuation range, so q is a
  1-D root (Brent, :func:`q_for_tip_angle`).
* Any robot, tip point (and optionally direction): ``scipy.optimize.least_squares`` (dogbox:
  bounds as boxes) over the joints within their limits — each q_k in its checks' range, θ_k free
  (bounded to ±2π, reported in (−π, π]), z₀ in ``robot.z0_range`` when given (else held at its
  value or 0). The Jacobian is a central difference, one vectorised forward-kinematics call.
  The direction residual is weighted by the robot's length, so 1 rad of direction error counts as
  much as that many mm.

Starts come from an :class:`Atlas`: the tip over a grid of the *reduced* joints (each q_k on an
even grid over its range, each relative turn θ_k − θ_{k−1} every 22.5°, θ₁ = 0, z₀ = 0). Turning
every θ by α turns the robot about the base z axis (the transmissions' coupling depends only on
relative turns) and z₀ shifts it along z, so for a target each sample's best turn (to the target's
azimuth) and best z₀ (clipped to its range) are closed forms: the atlas gives the exact distance
from the target to every sample's orbit at once. The local solves start from the grid's local
minima of that distance (one per basin), nearest first: at most :data:`MAX_STARTS` of them, each
at most :data:`MAX_NFEV` evaluations and :data:`MAX_EVALS` over all, stopping at the first that
reaches the target, so a reachable and an unreachable target cost the same bounded work. (No
basin is skipped for looking far: a narrow basin's minimum can lie far below its grid samples.) A target farther from the base axis segment than
the robot's longest centreline (:attr:`Atlas.reach_mm`) is known unreachable at once
(:attr:`Solution.beyond_reach`); the same budget then goes to its nearest point. Reached means the
best residual is within ``tol``; otherwise the nearest point found is reported: never farther than
the nearest atlas sample, and within :data:`NEAREST_MM` or :data:`NEAREST_SHARE` of the distance
(whichever is larger) of the nearest point (the budget stops Gauss–Newton's slow, linear convergence on a far target; tests/test_inverse.py
checks it against dense scans, bench/bench_robot.py prints the gap to unbounded solves).
Units: mm, rad.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from itertools import product

import numpy as np

from cppr_fab.model import kinematics as kin
from cppr_fab.model import mechanics as mech
from cppr_fab.model.robot import ResolvedRobot

#: position tolerance that counts as reached by default, mm: a thousandth of a print tolerance, far
#: above the solver's ~1e-9 mm and the forward model's ~1e-10 mm noise
TOL_MM = 1e-3
#: bounds of a tolerance given by the caller, mm: below 1e-9 the forward model's round-off decides;
#: above 1 mm "reached" says little about a robot a few mm across
TOL_RANGE_MM = (1e-9, 1.0)
#: largest |coordinate| of a target, mm (1 km): far beyond any robot, and far below where squared
#: distances overflow (1e154 mm)
TARGET_BOUND_MM = 1e6
#: local solves per target at most, evaluations (one vectorised FK call each) per solve and over all
#: of them; a later start runs only while at least _MIN_EVALS are left.
MAX_STARTS, MAX_NFEV, MAX_EVALS, _MIN_EVALS = 3, 10, 20, 5
#: A target with a direction has as many constraints as a two-segment robot with z₀ has joints:
#: isolated solutions, which the grid finds less often in its first basins, and a stiffer problem
#: (a start 0.1 rad off took 46 evaluations): twice the starts, five times the evaluations.
POSE_SCALE = (2, 5)
#: how much farther than the true nearest point an unreachable target's reported one may be after
#: the evaluation budget: NEAREST_MM or NEAREST_SHARE of the distance, whichever is larger (module
#: docstring; the bench's worst against unbounded solves is a quarter of it)
NEAREST_MM, NEAREST_SHARE = 0.02, 5e-3
_STEP = 1e-6  # central-difference step in mm or rad: truncation ~1e-12 against round-off ~1e-10 / 1e-6
_TURNS = 16  # relative turns per later segment in the atlas (every 22.5°)
#: samples aimed at (per-segment q counts follow from it): a quarter of this picked a basin up to
#: 0.09 mm worse than the nearest for targets near the workspace (bench); this, under 0.01 mm
_ATLAS_SIZE = 8192


@dataclass(frozen=True)
class Solution:
    """An IK answer: joints, where they put the tip, and whether that is the target."""

    z0: float
    q: np.ndarray  # (K,) mm
    theta: np.ndarray  # (K,) rad in (−π, π]
    tip: np.ndarray  # (3,) mm
    direction: np.ndarray  # (3,) unit
    residual_mm: float  # |tip − target|
    direction_error_rad: float | None
    reachable: bool
    tol_mm: float = TOL_MM  # the tolerance it was judged by
    beyond_reach: bool = False  # decided at once: farther than the robot's longest centreline
    evaluations: int = 0  # vectorised forward-kinematics calls the local solves made


def q_for_tip_angle(rr: ResolvedRobot, angle: float) -> float:
    """q (mm) that turns a one-segment robot's tip by ``angle`` (rad) in its bending plane.

    Raises ValueError when the angle is outside what the actuation range reaches.
    """
    from scipy.optimize import brentq

    if rr.m != 1:
        raise ValueError("q_for_tip_angle is for one-segment robots; use solve for several segments")
    seg = rr.segments[0]
    p = seg.pairs

    def tip_angle(q: float) -> float:
        if seg.as_built is None:
            return float(mech.shape(p, mech.solve_q(p, [q]), seg.design.tip_length).theta[0, -1])
        from cppr_fab.model.as_built import segment_state  # the segment as built, moving out

        return float(mech.shape(*segment_state(seg.design, seg.as_built, p, [q]), seg.design.tip_length).theta[0, -1])

    lo, hi = seg.q_range
    a_lo, a_hi = tip_angle(lo), tip_angle(hi)
    if not min(a_lo, a_hi) <= angle <= max(a_lo, a_hi):
        raise ValueError(f"tip angle {np.degrees(angle):.6g}° is outside the reachable "
                         f"[{np.degrees(a_lo):.6g}°, {np.degrees(a_hi):.6g}°] of q ∈ [{lo:.6g}, {hi:.6g}] mm")
    return float(brentq(lambda q: tip_angle(q) - angle, lo, hi, xtol=1e-13, rtol=1e-15))


# --------------------------------------------------------------------------- atlas


@dataclass(frozen=True)
class Atlas:
    """Tip samples over the reduced joints (module docstring), mm and rad.

    ``q`` (N, K) and ``rel`` (N, K) the joints (rel[:, 0] = θ₁ = 0, rel[:, k] = θ_k − θ_{k−1});
    ``rho``, ``phi``, ``z`` (N,) the tip's distance from the base axis, azimuth and height at
    z₀ = 0; ``directions`` (N, 3) the tip's unit z axis; ``shape`` the grid's shape (q₁, then q_k and
    the turn θ_k − θ_{k−1} per later segment; the samples are in C order over it);
    ``reach_mm`` the longest centreline from the robot base over the samples (S_K, eq 10), widened
    by 1 % of its spread over q (what the turns' coupling could add between samples), so no pose
    puts the tip farther than that from its base point (0, 0, z₀).
    """

    q: np.ndarray
    rel: np.ndarray
    rho: np.ndarray
    phi: np.ndarray
    z: np.ndarray
    directions: np.ndarray
    shape: tuple[int, ...]
    reach_mm: float


def _grid_counts(K: int) -> int:
    """q values per segment so that the atlas holds about :data:`_ATLAS_SIZE` samples (at least 3)."""
    per_q = _ATLAS_SIZE / _TURNS ** (K - 1)
    return max(3, int(round(per_q ** (1.0 / K))))


def build_atlas(rr: ResolvedRobot) -> Atlas:
    """The atlas of ``rr`` (one vectorised forward-kinematics call over ~8 000 joint sets)."""
    K = rr.m
    nq = _grid_counts(K)
    qs = [np.linspace(*s.q_range, nq) for s in rr.segments]
    turns = np.arange(_TURNS) * (2 * np.pi / _TURNS) - np.pi
    axes = [qs[0]] + [a for k in range(1, K) for a in (qs[k], turns)]
    G = np.array(list(product(*axes)), float).reshape(-1, 2 * K - 1)
    q = np.column_stack([G[:, 0]] + [G[:, 2 * k - 1] for k in range(1, K)])
    rel = np.column_stack([np.zeros(len(G))] + [G[:, 2 * k] for k in range(1, K)])
    pose = kin.forward(rr, kin.joints(0.0, q, np.cumsum(rel, axis=1)))
    tip = pose.tip_position
    arc = pose.arc[:, -1]
    reach = float(arc.max() + 0.01 * (arc.max() - arc.min()))
    return Atlas(q=q, rel=rel, rho=np.hypot(tip[:, 0], tip[:, 1]), phi=np.arctan2(tip[:, 1], tip[:, 0]),
                 z=tip[:, 2].copy(), directions=pose.tip_direction.copy(),
                 shape=tuple(len(a) for a in axes), reach_mm=reach)


_ATLASES: dict[int, tuple[weakref.ref, Atlas]] = {}


def atlas_of(rr: ResolvedRobot) -> Atlas:
    """``rr``'s atlas, built once per resolved robot and kept while the robot lives."""
    hit = _ATLASES.get(id(rr))
    if hit is not None and hit[0]() is rr:
        return hit[1]
    at = build_atlas(rr)
    key = id(rr)
    _ATLASES[key] = (weakref.ref(rr, lambda _ref: _ATLASES.pop(key, None)), at)
    return at


# --------------------------------------------------------------------------- the problem


class _Problem:
    """The joint vector x = [z0?, q_1, θ_1, …] with bounds, and vectorised residuals."""

    def __init__(self, rr: ResolvedRobot, target, direction):
        self.rr, self.K = rr, rr.m
        self.target = np.asarray(target, float)
        self.dir = None if direction is None else unit(direction)
        z0r = rr.robot.z0_range
        self.free_z0 = z0r is not None and z0r[1] > z0r[0]
        self.z0_span = (0.0, 0.0) if z0r is None else (float(z0r[0]), float(z0r[1]))
        lo, hi = [], []
        if self.free_z0:
            lo.append(z0r[0])
            hi.append(z0r[1])
        for s in rr.segments:
            lo += [s.q_range[0], -2 * np.pi]
            hi += [s.q_range[1], 2 * np.pi]
        self.lo, self.hi = np.array(lo), np.array(hi)
        self.o = 1 if self.free_z0 else 0
        # the direction weight: the robot's straight length, mm per rad
        self.weight = max(s.design.outer_length for s in rr.segments)

    def joints(self, X: np.ndarray) -> kin.Joints:
        X = np.atleast_2d(X)
        z0 = X[:, 0] if self.free_z0 else np.full(X.shape[0], self.z0_span[0])
        return kin.joints(z0, X[:, self.o::2], X[:, self.o + 1::2])

    def residuals(self, X: np.ndarray) -> tuple[np.ndarray, kin.Pose]:
        pose = kin.forward(self.rr, self.joints(X))
        r = pose.tip_position - self.target
        if self.dir is not None:
            r = np.concatenate([r, self.weight * (pose.tip_direction - self.dir)], axis=1)
        return r, pose

    def axis_distance(self) -> float:
        """Distance from the target to the segment of base points (0, 0, z₀) over z₀'s range, mm."""
        x, y, z = self.target
        lo, hi = self.z0_span
        return float(np.hypot(np.hypot(x, y), z - np.clip(z, lo, hi)))

    def orbit_starts(self, at: Atlas) -> tuple[np.ndarray, np.ndarray]:
        """Every atlas sample turned by its best turn α and shifted by its best z₀: the joint
        vectors (N, n) and their residual cost (N,), the exact least squared residual over the
        sample's orbit. Position only, α turns the sample to the target's azimuth; with a direction
        it is the weighted 2-D Procrustes angle of the (x, y) parts of position and direction."""
        x, y, z = self.target
        turn = np.arctan2(y, x) - at.phi
        if self.dir is not None:
            px, py = at.rho * np.cos(at.phi), at.rho * np.sin(at.phi)
            d, w2 = at.directions, self.weight ** 2
            cross = px * y - py * x + w2 * (d[:, 0] * self.dir[1] - d[:, 1] * self.dir[0])
            dot = px * x + py * y + w2 * (d[:, 0] * self.dir[0] + d[:, 1] * self.dir[1])
            turn = np.arctan2(cross, dot)
        dz = z - at.z
        z0 = np.clip(dz, *self.z0_span) if self.free_z0 else np.full_like(dz, self.z0_span[0])
        c, s = np.cos(turn), np.sin(turn)
        px, py = at.rho * np.cos(at.phi + turn), at.rho * np.sin(at.phi + turn)
        cost = (px - x) ** 2 + (py - y) ** 2 + (dz - z0) ** 2
        if self.dir is not None:  # the turned direction's error, weighted as in the residual
            d = at.directions
            turned = np.column_stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1], d[:, 2]])
            cost = cost + self.weight ** 2 * np.sum((turned - self.dir) ** 2, axis=1)
        theta = np.mod(np.cumsum(at.rel, axis=1) + turn[:, None] + np.pi, 2 * np.pi) - np.pi
        X = np.empty((len(turn), len(self.lo)))
        if self.free_z0:
            X[:, 0] = z0
        X[:, self.o::2], X[:, self.o + 1::2] = at.q, theta
        return X, cost

    def starts(self, X: np.ndarray, cost: np.ndarray, at: Atlas, count: int) -> np.ndarray:
        """Up to ``count`` starts: the atlas samples whose cost no grid neighbour beats (one per
        basin of the sampled distance; q axes end at the range, relative turns wrap), best first,
        one of each pair of equal cost."""
        from scipy.ndimage import minimum_filter

        c = cost.reshape(at.shape)
        modes = ["nearest"] + [m for _ in range(1, self.K) for m in ("nearest", "wrap")]
        local = np.flatnonzero((c <= minimum_filter(c, size=3, mode=modes)).ravel())
        order = local[np.argsort(cost[local], kind="stable")]
        # a basin's mirror image (every turn negated: the robot is symmetric about its bending plane)
        # has the same cost to round-off: one start for both
        v = cost[order]
        keep = np.concatenate([[True], np.abs(np.diff(v)) > 1e-9 * np.maximum(v[1:], 1e-12)])
        return X[order[keep][:count]]


def unit(v) -> np.ndarray:
    """``v`` (3,) divided by its length, computed without overflow (scaled by its largest entry
    first). Raises ValueError for a non-finite or zero vector."""
    v = np.asarray(v, float)
    big = float(np.max(np.abs(v))) if v.size else 0.0
    if not np.all(np.isfinite(v)) or big == 0.0:
        raise ValueError("a direction must be finite and non-zero")
    w = v / big
    return w / np.linalg.norm(w)


def solve(rr: ResolvedRobot, target, direction=None, tol: float = TOL_MM, atlas: Atlas | None = None) -> Solution:
    """Joints within their limits that put the tip at ``target`` (3,) mm, and its z axis along
    ``direction`` (3,) when given (module docstring); ``tol`` mm decides "reached" (position, and
    the weighted direction error). ``atlas`` defaults to :func:`atlas_of` ``rr``.

    Raises ValueError for a non-finite target, a coordinate beyond :data:`TARGET_BOUND_MM`, a
    tolerance outside :data:`TOL_RANGE_MM` or a zero direction."""
    from scipy.optimize import least_squares

    target = np.asarray(target, float)
    if target.shape != (3,) or not np.all(np.isfinite(target)) or np.max(np.abs(target)) > TARGET_BOUND_MM:
        raise ValueError(f"a target must be three finite coordinates within ±{TARGET_BOUND_MM:g} mm")
    if not TOL_RANGE_MM[0] <= tol <= TOL_RANGE_MM[1]:
        raise ValueError(f"tol must lie in [{TOL_RANGE_MM[0]:g}, {TOL_RANGE_MM[1]:g}] mm")
    at = atlas_of(rr) if atlas is None else atlas
    pr = _Problem(rr, target, direction)
    beyond = pr.axis_distance() > at.reach_mm + tol
    more, longer = (1, 1) if direction is None else POSE_SCALE
    X0 = pr.starts(*pr.orbit_starts(at), at, more * MAX_STARTS)
    n = X0.shape[1]
    eye = np.eye(n) * _STEP
    cache: dict = {}
    best: dict = {"cost": np.inf}

    def fun(x):
        # one vectorised call gives the residual and the central-difference Jacobian at x;
        # least_squares asks for jac(x) right after fun(x) at the same x
        r, pose = pr.residuals(np.concatenate([x[None, :], x + eye, x - eye]))
        cache["x"], cache["J"] = x.copy(), ((r[1:n + 1] - r[n + 1:]) / (2 * _STEP)).T
        cost = float(r[0] @ r[0])
        if cost < best["cost"]:  # the best point evaluated by any start: never worse than a start
            best.update(cost=cost, x=x.copy(), r=r[0].copy(), tip=pose.tip_position[0].copy(),
                        dir=pose.tip_direction[0].copy())
        return r[0]

    def jac(x):
        if "x" not in cache or not np.array_equal(cache["x"], x):
            fun(x)
        return cache["J"]

    def reached(r: np.ndarray) -> bool:
        return bool(np.linalg.norm(r[:3]) <= tol and (pr.dir is None or np.linalg.norm(r[3:]) <= tol))

    left = budget = longer * MAX_EVALS
    for x0 in X0:
        # tolerances: a reachable target converges quadratically far below any tol; an unreachable
        # one stops when the squared distance changes by less than 1e-10 of itself in a step
        sol = least_squares(fun, np.clip(x0, pr.lo, pr.hi), jac=jac, bounds=(pr.lo, pr.hi), method="dogbox",
                            xtol=1e-14, ftol=1e-10, gtol=1e-14, max_nfev=min(left, longer * MAX_NFEV))
        left -= sol.nfev
        if reached(best["r"]) or left < _MIN_EVALS:
            break
    x = best["x"]
    j = pr.joints(x)
    theta = np.mod(j.theta[0] + np.pi, 2 * np.pi) - np.pi
    theta = np.where(theta == -np.pi, np.pi, theta)
    residual = float(np.linalg.norm(best["r"][:3]))
    dir_err = None
    if pr.dir is not None:
        chord = float(np.linalg.norm(best["dir"] - pr.dir))
        dir_err = float(2 * np.arcsin(min(1.0, chord / 2)))  # exact angle, precise when small
    return Solution(z0=float(j.z0[0]), q=j.q[0].copy(), theta=theta, tip=best["tip"], direction=best["dir"],
                    residual_mm=residual, direction_error_rad=dir_err, reachable=reached(best["r"]), tol_mm=tol,
                    beyond_reach=beyond, evaluations=budget - left)
