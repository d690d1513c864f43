"""Spatial forward kinematics of a robot of nested tube pairs (multisegment.md, frames).

Joints: z₀ (mm, translation of the whole robot along the base z axis) and, per segment k, q_k (mm,
push-pull as in the planar model) and θ_k (rad, rotation of pair k's base about the base z axis,
right-handed from the base x axis). The transmissions are torsionally rigid, so pair k's bending
plane is turned by Δθ_k = θ_k − θ_{k−1} (θ₀ = 0) against pair k − 1's frame.

With Rz(a) a rotation about z, Tz(s) a translation along z and P_k(q_k) pair k's planar transform
from its notch 1 base to its tip (eq 13 and the tip length, x–z plane):

    F_1 = Tz(z₀) Rz(θ₁) Tz(b₁),   F_tip,k = F_k P_k(q_k),
    F_k = F_tip,k−1 Rz(Δθ_k) Tz(b_k − S_{k−1}(q_{k−1}))   (k ≥ 2),

where b_k is segment k's base length and S_k = b_k + Σ_j (l_j + c) + tip_length_k its centreline
arc length to the tip (l_j from eq 10, so S_k changes with q_k). Everything is vectorised over m
joint sets: one Newton solve per segment for all m at once (:func:`mechanics.solve_q`).
All frames are 4×4 homogeneous transforms in mm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cppr_fab.model import mechanics as mech
from cppr_fab.model.robot import ResolvedRobot, pairs_at


@dataclass(frozen=True)
class Joints:
    """m joint sets: z0 (m,) mm, q (m, K) mm, theta (m, K) rad."""

    z0: np.ndarray
    q: np.ndarray
    theta: np.ndarray

    @property
    def m(self) -> int:
        return self.z0.shape[0]


def joints(z0, q, theta) -> Joints:
    """Coerce joint arrays: q and theta (m, K) or (K,); z0 scalar or (m,). Raises ValueError on
    shapes that disagree or non-finite values."""
    q = np.atleast_2d(np.asarray(q, float))
    theta = np.atleast_2d(np.asarray(theta, float))
    if q.shape != theta.shape:
        raise ValueError(f"q {q.shape} and theta {theta.shape} must have the same shape (m, K)")
    z0 = np.broadcast_to(np.asarray(z0, float), (q.shape[0],)).copy()
    if not (np.isfinite(q).all() and np.isfinite(theta).all() and np.isfinite(z0).all()):
        raise ValueError("joint values must be finite")
    return Joints(z0=z0, q=q, theta=theta)


def rot_z(a) -> np.ndarray:
    """(…, 4, 4) rotation by a (rad) about z."""
    a = np.asarray(a, float)
    T = np.zeros(a.shape + (4, 4))
    c, s = np.cos(a), np.sin(a)
    T[..., 0, 0], T[..., 0, 1], T[..., 1, 0], T[..., 1, 1] = c, -s, s, c
    T[..., 2, 2] = T[..., 3, 3] = 1.0
    return T


def trans_z(s) -> np.ndarray:
    """(…, 4, 4) translation by s (mm) along z."""
    s = np.asarray(s, float)
    T = np.broadcast_to(np.eye(4), s.shape + (4, 4)).copy()
    T[..., 2, 3] = s
    return T


@dataclass(frozen=True)
class Pose:
    """Forward kinematics of m joint sets of a K-segment robot.

    ``tip``: (m, 4, 4) robot tip frame; ``bases`` / ``tips``: (m, K, 4, 4) each segment's notch 1
    base frame F_k and tip frame F_tip,k; ``arc``: (m, K) S_k, mm; ``states``: each segment's
    :class:`mechanics.State`; ``shapes``: each segment's planar :class:`mechanics.Shape` (its own
    frame).
    """

    tip: np.ndarray
    bases: np.ndarray
    tips: np.ndarray
    arc: np.ndarray
    states: tuple[mech.State, ...]
    shapes: tuple[mech.Shape, ...]

    @property
    def tip_position(self) -> np.ndarray:
        """(m, 3) mm."""
        return self.tip[:, :3, 3]

    @property
    def tip_direction(self) -> np.ndarray:
        """(m, 3) unit z axis of the tip frame."""
        return self.tip[:, :3, 2]


def forward(rr: ResolvedRobot, j: Joints, direction: int = +1) -> Pose:
    """Frames of every segment for m joint sets (module docstring). Raises ValueError for a q the
    model cannot reach (see :func:`mechanics.solve_q`) or a wrong number of segments. A segment
    with a calibration block is solved as built (:mod:`cppr_fab.model.as_built`), moving
    ``direction`` (+1 outward, −1 back)."""
    K = rr.m
    if j.q.shape[1] != K:
        raise ValueError(f"the robot has {K} segment(s); joint sets give {j.q.shape[1]}")
    m = j.m
    bases = np.zeros((m, K, 4, 4))
    tips = np.zeros((m, K, 4, 4))
    arc = np.zeros((m, K))
    states, shapes = [], []
    prev_theta = j.theta[:, 0]
    for k, seg in enumerate(rr.segments):
        d = seg.design
        p = pairs_at(seg, k, j.theta, j.q)
        if k == 0:
            F = rot_z(j.theta[:, 0])
            F[:, 2, 3] = j.z0 + d.base_length  # Tz(z₀) Rz(θ₁) Tz(b₁)
        else:
            F = _turned_and_moved(tips[:, k - 1], j.theta[:, k] - prev_theta, d.base_length - arc[:, k - 1])
            prev_theta = j.theta[:, k]
        if seg.as_built is None:
            st = mech.solve_q(p, j.q[:, k])
        else:  # the segment as built (docs/as-built.md); the paper's path above stays untouched
            from cppr_fab.model.as_built import segment_state

            p, st = segment_state(d, seg.as_built, p, j.q[:, k], direction)
        sh = mech.shape(p, st, d.tip_length)
        bases[:, k] = F
        tip = mech.Shape(x=sh.x[:, -1:], z=sh.z[:, -1:], theta=sh.theta[:, -1:])  # the tip's frame only
        tips[:, k] = F @ tip.frames()[:, 0]
        arc[:, k] = d.base_length + st.l.sum(axis=1) + p.n * p.c + d.tip_length
        states.append(st)
        shapes.append(sh)
    return Pose(tip=tips[:, -1], bases=bases, tips=tips, arc=arc, states=tuple(states), shapes=tuple(shapes))


def _turned_and_moved(F: np.ndarray, a: np.ndarray, s: np.ndarray) -> np.ndarray:
    """F Rz(a) Tz(s) for (m, 4, 4) frames F, angles a (m,) rad and lengths s (m,) mm, written out
    (Rz turns the x and y columns, Tz moves the origin along the new z column)."""
    c, sn = np.cos(a)[:, None], np.sin(a)[:, None]
    out = F.copy()
    out[:, :, 0] = c * F[:, :, 0] + sn * F[:, :, 1]
    out[:, :, 1] = c * F[:, :, 1] - sn * F[:, :, 0]
    out[:, :, 3] = F[:, :, 3] + s[:, None] * F[:, :, 2]
    return out


def tip_positions(rr: ResolvedRobot, j: Joints) -> np.ndarray:
    """(m, 3) tip positions, mm (:func:`forward`)."""
    return forward(rr, j).tip_position


def centreline(rr: ResolvedRobot, pose: Pose) -> np.ndarray:
    """(m, P, 3) points along the robot, mm: the robot base, then per segment every notch base and
    bend end (eq 11) and its tip. Straight between the points except over a bend (a circular arc
    from a notch base to its bend end)."""
    m = pose.tip.shape[0]
    pts = [np.broadcast_to(pose.bases[:, 0] @ trans_z(-rr.segments[0].design.base_length), (m, 4, 4))[:, None, :3, 3]]
    for k, (st, sh) in enumerate(zip(pose.states, pose.shapes)):
        u, w, _ = mech._bend(st.kappa, st.l)
        c, s = np.cos(sh.theta[:, :-1]), np.sin(sh.theta[:, :-1])
        ends = np.stack([sh.x[:, :-1] + c * u + s * w, np.zeros_like(u), sh.z[:, :-1] - s * u + c * w], axis=-1)
        bases = np.stack([sh.x[:, :-1], np.zeros_like(u), sh.z[:, :-1]], axis=-1)
        local = np.stack([bases, ends], axis=2).reshape(m, -1, 3)  # base_1, end_1, base_2, …
        tip = np.stack([sh.x[:, -1], np.zeros(m), sh.z[:, -1]], axis=-1)[:, None]
        local = np.concatenate([local, tip], axis=1)
        F = pose.bases[:, k]
        pts.append(np.einsum("mij,mpj->mpi", F[:, :3, :3], local) + F[:, None, :3, 3])
    return np.concatenate(pts, axis=1)
