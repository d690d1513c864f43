"""Nonlinear statics of a multi-segment robot under load at fixed joints (docs/loads.md, "Robots").

Every pair k is the planar chain of :mod:`statics` (k elements per notch, rigid parts rigid) with
its coupled notch pairs at the joint set (``robot.pairs_at``: the later segments' transmission
tubes in its notches, ``EI_t``), placed in space by the frames of :mod:`kinematics`:

    G_1 = Tz(z₀) Rz(θ₁),   G_k = F_tip,k−1 Rz(θ_k − θ_k−1) Tz(−S_k−1(q_k−1)),   F_tip,k = G_k · P_k

with P_k the chain's loaded tip (x, z, heading) in its own x–z plane (G_k Tz(b_k) is kinematics' F_k;
S_k−1 the unloaded centreline arc, the q's are held). Unknowns: each chain's free κ_o and Δτ_k,
stacked. Each chain's moment balance and length constraint are :func:`statics.residual` with every
load distal to it in its frame: the loads riding on the chain itself, and one point at its tip
carrying the resultant of everything beyond (its force, and its moment about that tip in the
deformed robot) — the later segments bear on pair k through the tubes in its bore. Solved by
Newton's method with the exact (complex-step) Jacobian from the unloaded state, ``scipy.optimize.root``
(hybr) when it fails, and load continuation when both fail. Many cases at many joint sets (a
check's) solve together in :mod:`robot_batch`, with this solve for what its iteration leaves.

Out of each pair's bending plane the response is linear about that equilibrium
(:mod:`robot_response`, which also assembles what the commands report).

Loads: a point at robot arc length s (mm, along the unactuated robot, 0 ≤ s ≤ L_m) rides on the
outermost tube there: segment k for L_k−1 < s ≤ L_k (L_k the segment's straight length from the
robot base), at the point dividing its exposed part [S_k−1(q), L_k] (own arc) in the same ratio as s
divides [L_k−1, L_k] (exactly s at q = 0; the tip is the tip). Gravity acts on every segment's tubes:
where a segment runs inside an earlier one its weight is carried by that one's pieces, spread evenly
over that pair's exposed part (its own length there, S_k − S_k−1, so every tube weighs exactly its
length; the transmission cuts' missing mass is ignored). Base frame, mm, N, N·mm, rad.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from cppr_fab.model import kinematics as kin
from cppr_fab.model import loads as ld
from cppr_fab.model import statics as stx
from cppr_fab.model.robot import ResolvedRobot, pairs_at


@dataclass(frozen=True)
class Setup:
    """A robot at one joint set, discretised: ``chains`` per segment, ``arc`` (K,) S_k(q) mm,
    ``L`` (K,) each segment's straight length from the robot base (its tip's robot arc), mm."""

    rr: ResolvedRobot
    z0: float
    q: np.ndarray
    theta: np.ndarray
    chains: tuple[stx.Chain, ...]
    arc: np.ndarray
    L: np.ndarray

    @property
    def length(self) -> float:
        return float(self.L[-1])


def setup(rr: ResolvedRobot, z0: float, q, theta, k: int = stx.DEFAULT_K,
          actuator_stiffness: float | None = None) -> Setup:
    """Chains of every segment at joints (z0 mm, q (K,) mm, θ (K,) rad), every actuator of
    ``actuator_stiffness`` (N/mm, None: rigid). ValueError for a q the model cannot reach."""
    return setups(rr, [(z0, q, theta)], k, actuator_stiffness)[0]


def setups(rr: ResolvedRobot, samples, k: int = stx.DEFAULT_K, actuator_stiffness: float | None = None) -> list[Setup]:
    """:func:`setup` of every joint set (z0, q, θ) of ``samples``, their kinematics and transmission
    stiffness in one batched call each."""
    j = kin.joints([s[0] for s in samples], [s[1] for s in samples], [s[2] for s in samples])
    pose = kin.forward(rr, j)
    pairs = [pairs_at(seg, i, j.theta, j.q) for i, seg in enumerate(rr.segments)]
    out = []
    for m in range(j.m):
        chains = []
        for i, seg in enumerate(rr.segments):
            p = pairs[i]
            if p.EI_t is not None:
                p = dataclasses.replace(p, EI_t=np.asarray(p.EI_t)[m])
            chains.append(stx.chain(seg.design, float(j.q[m, i]), k=k, pairs=p, actuator_stiffness=actuator_stiffness))
        L = np.array([c.length for c in chains])
        if np.any(np.diff(L) <= 0):
            raise ValueError("every segment must reach beyond the one before it")
        out.append(Setup(rr=rr, z0=float(j.z0[m]), q=j.q[m].copy(), theta=j.theta[m].copy(), chains=tuple(chains),
                         arc=pose.arc[m].copy(), L=L))
    return out


# --------------------------------------------------------------------------- loads on the chains


@dataclass(frozen=True)
class Loads:
    """Every load of a case: ``ride`` (P,) segment, ``s`` (P,) its chain's arc, F, M (P, 3) base frame
    (N, N·mm; (I, P, 3) for I cases on one layout, :func:`robot_batch.loads_many`); ``lays`` per
    chain: its own loads (sorted by s, ``index`` into the P loads, −1 for the tip transfer point of
    chains before the last)."""

    ride: np.ndarray
    s: np.ndarray
    F: np.ndarray
    M: np.ndarray
    lays: tuple[ld.Layout, ...]
    index: tuple[np.ndarray, ...]
    placed: tuple[stx.Placed, ...]  # the lays placed on their chains (the forces are passed apart)


def _gravity(su: Setup, g) -> tuple[list, list, list]:
    """Gravity lumps (ride, chain s, force) of every segment's tubes (module docstring)."""
    ride, s, F = [], [], []
    for i, ch in enumerate(su.chains):
        if ch.wpm is None:
            raise ValueError(f"segment {i + 1}: {ch.density_problem}")
    for i, ch in enumerate(su.chains):
        e0 = 0.0 if i == 0 else float(su.arc[i - 1])
        # the later segments' (uncut) tubes inside, spread over this chain's exposed part: their own
        # length there is S_i − S_i−1 (centreline), the chain's L_i − S_i−1, so every tube weighs its length
        inner = sum(float(c.wpm[0]) for c in su.chains[i + 1:])
        if inner:
            inner *= (float(su.arc[i]) - e0) / (ch.length - e0)
        w = ch.wpm + inner
        start, length = ch.starts, ch.lengths
        inside = start >= e0
        part = np.where(inside, length, np.clip(start + length - e0, 0.0, None))
        mid = np.where(inside, start + 0.5 * length, e0 + 0.5 * part)
        keep = part > 0
        mass = w * part
        ride += [i] * int(keep.sum())
        s += list(mid[keep])
        F += list(mass[keep][:, None] * np.asarray(g, float)[None, :])
    return ride, s, F


def _exposed(su: Setup, r: int, s: float) -> float:
    """Segment r's own arc (mm) of robot arc s in (L_r−1, L_r]: its exposed length [S_r−1(q), L_r]
    divided in the same ratio (the identity at q = 0, where S = L; the tip is its tip)."""
    a, L0, L1 = float(su.arc[r - 1]), float(su.L[r - 1]), float(su.L[r])
    return a + (s - L0) * (L1 - a) / (L1 - L0)


def _points(su: Setup, case: ld.LoadCase) -> tuple[list, list, list, list]:
    """(ride, chain s, F, M) of every load of ``case`` on the robot's chains (:func:`loads`)."""
    K = len(su.chains)
    ride, s, F, M = [], [], [], []
    for i, p in enumerate(case.points):
        si = su.length if p.s is None else float(p.s)
        if not 0.0 <= si <= su.length * (1 + 1e-12):
            raise ValueError(f"load {i + 1}: arc length s = {si:.6g} mm is outside the robot: 0 ≤ s ≤ "
                             f"{su.length:.6g} mm")
        si = min(si, su.length)
        r = int(min(np.searchsorted(su.L, si, side="left"), K - 1))
        ride.append(r)
        s.append(si if r == 0 else _exposed(su, r, si))
        F.append(p.force)
        M.append(p.moment)
    if case.gravity is not None and any(case.gravity):
        gr, gs, gF = _gravity(su, case.gravity)
        ride += gr
        s += gs
        F += gF
        M += [(0.0, 0.0, 0.0)] * len(gs)
    F = np.array(F, float).reshape(-1, 3)
    M = np.array(M, float).reshape(-1, 3)
    if not (np.all(np.isfinite(F)) and np.all(np.isfinite(M))):
        raise ValueError("loads must be finite (forces in N, moments in N·mm, gravity in m/s²)")
    return ride, s, F, M


def loads(su: Setup, case: ld.LoadCase) -> Loads:
    """The case on the robot's chains. ValueError for an arc length outside the robot, non-finite
    loads, or gravity on a tube without density (naming ``density_g_cm3``)."""
    ride, s, F, M = _points(su, case)
    return _laid(su, np.array(ride, int), np.array(s, float), F, M)


def _laid(su: Setup, ride, s, F, M) -> Loads:
    """Loads (forces F, M (P, 3), or (C, P, 3) for C cases) laid on the chains, sorted by s."""
    K = len(su.chains)
    lays, index = [], []
    for i, ch in enumerate(su.chains):
        own = np.flatnonzero(ride == i)
        own = own[np.argsort(s[own], kind="stable")]
        ps, pF, pM = s[own], F[..., own, :], M[..., own, :]
        if i < K - 1:  # the resultant of every later load, at this chain's tip (set per geometry)
            own = np.append(own, -1)
            tip = F[..., ride > i, :].sum(axis=-2)[..., None, :]
            ps, pF, pM = np.append(ps, ch.length), np.concatenate([pF, tip], axis=-2), np.concatenate(
                [pM, np.zeros_like(tip)], axis=-2)
        piece, frac = ld.attach(ps, ch.starts, ch.lengths)
        lays.append(ld.Layout(piece=piece, frac=frac, s=ps, F=pF, M=pM))
        index.append(own)
    # placed with one row's forces: the robot passes every force to the residual apart (F_loc)
    placed = tuple(stx.place(ch, dataclasses.replace(l, F=l.F if l.F.ndim == 2 else l.F[0]))
                   for ch, l in zip(su.chains, lays))
    return Loads(ride=ride, s=s, F=F, M=M, lays=tuple(lays), index=tuple(index), placed=placed)


def _rows(a, B: int):
    """Per-row loads (B, P, 3) of a layout's F or M: (P, 3) shared by every row, or (I, P, 3) one per
    item with B = I·m rows, m consecutive rows per item (its complex-step columns)."""
    if a.ndim == 2:
        return np.broadcast_to(a, (B,) + a.shape)
    return a if a.shape[0] == B else np.repeat(a, B // a.shape[0], axis=0)


# --------------------------------------------------------------------------- frames and residual


def _rz(a, B):
    R = np.zeros((B, 3, 3), np.result_type(a, float))
    c, s = np.cos(a), np.sin(a)
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1.0
    return R


def _ry(a):
    """(B, 3, 3) rotation about y by a (B,): columns the tip's x (cos a, 0, −sin a), y, z (sin a, 0, cos a)."""
    R = np.zeros(a.shape + (3, 3), a.dtype)
    c, s = np.cos(a), np.sin(a)
    R[:, 0, 0], R[:, 0, 2], R[:, 2, 0], R[:, 2, 2], R[:, 1, 1] = c, s, -s, c, 1.0
    return R


@dataclass(frozen=True)
class Frames:
    """Per chain (lists over K): rotation R (B, 3, 3) and origin o (B, 3) of G_k, tip rotation and
    origin, own load positions (B, P_k, 3) base frame, the forces F_loc (B, P_k, 3) in G_k."""

    R: list
    o: list
    R_tip: list
    o_tip: list
    r: list
    F_loc: list
    geo: list  # each chain's statics.Geometry (reused by its residual)


def split(su: Setup, X):
    sizes = [int(c.free.sum()) + 1 for c in su.chains]
    return np.split(X, np.cumsum(sizes)[:-1], axis=-1)


def frames(su: Setup, lo: Loads, X) -> Frames:
    """Pass 1, proximal to distal: every chain's frame, its deformed geometry, its loads' positions."""
    X = np.atleast_2d(X)
    B = X.shape[0]
    dt = X.dtype
    K = len(su.chains)
    # joints shared by every row, or one set per row (a set-up of :func:`rows`)
    theta, arc = np.broadcast_to(su.theta, (B, K)), np.broadcast_to(su.arc, (B, K))
    R = _rz(theta[:, 0], B).astype(dt)
    o = np.zeros((B, 3), dt)
    o[:, 2] = su.z0
    out = Frames([], [], [], [], [], [], [])
    for i, (ch, Xi) in enumerate(zip(su.chains, split(su, X))):
        lay = lo.lays[i]
        F_loc = np.einsum("bpk,bkl->bpl", _rows(lay.F, B), R)
        ko = np.zeros((B, ch.E), dt)
        ko[:, ch.free] = Xi[:, :-1]
        geo = stx.geometry(ch, ko, Xi[:, -1], lo.placed[i], F_loc)
        loc = np.stack([geo.xp, np.zeros_like(geo.xp), geo.zp], axis=-1)
        tip = np.stack([geo.x[:, -1], np.zeros_like(geo.x[:, -1]), geo.z[:, -1]], axis=-1)
        R_tip = R @ _ry(geo.th[:, -1])
        o_tip = o + np.einsum("bkl,bl->bk", R, tip)
        for name, v in (("R", R), ("o", o), ("R_tip", R_tip), ("o_tip", o_tip), ("F_loc", F_loc)):
            getattr(out, name).append(v)
        out.r.append(o[:, None, :] + np.einsum("bkl,bpl->bpk", R, loc))
        out.geo.append(geo)
        if i + 1 < len(su.chains):
            R = R_tip @ _rz(theta[:, i + 1] - theta[:, i], B)
            o = o_tip - arc[:, i, None] * R[:, :, 2]
    return out


def moments(su: Setup, lo: Loads, fr: Frames):
    """Pass 2, distal to proximal: each chain's loads' moments M_loc (B, P_k, 3) in its frame, the
    tip transfer point's moment taken about that tip in the deformed robot."""
    K = len(su.chains)
    out = [None] * K
    M0 = 0.0  # Σ r × F + M of the loads beyond the current chain, about the base origin
    for i in range(K - 1, -1, -1):
        lay, idx = lo.lays[i], lo.index[i]
        own = idx >= 0
        B = fr.r[i].shape[0]
        F, M = _rows(lay.F, B), _rows(lay.M, B)
        Mb = M.astype(np.result_type(fr.r[i], M))  # a copy
        if i < K - 1:
            Mb[:, -1] = M0 - np.cross(fr.o_tip[i], F[:, -1])
        out[i] = np.einsum("bpk,bkl->bpl", Mb, fr.R[i])
        M0 = M0 + np.sum(np.cross(fr.r[i][:, own], F[:, own]) + M[:, own], axis=1)
    return out


def residual(su: Setup, lo: Loads, X):
    """Stacked scaled residuals (B, N) of every chain (:func:`statics.residual`) at unknowns X (B, N)."""
    X = np.atleast_2d(X)
    fr = frames(su, lo, X)
    Ms = moments(su, lo, fr)
    parts = [stx.residual(ch, Xi, lo.placed[i], fr.F_loc[i], Ms[i], geo=fr.geo[i])
             for i, (ch, Xi) in enumerate(zip(su.chains, split(su, X)))]
    return np.concatenate(parts, axis=-1)


def unloaded_x(su: Setup) -> np.ndarray:
    return np.concatenate([stx.unloaded_x(c) for c in su.chains])


def _newton(su, lo, x0, tol, maxit: int = 12):
    """Newton's method with the exact Jacobian: one batched complex-step call gives both R(x) (the
    real part, exact to round-off for a step of 1e-30) and ∂R/∂x; the step is halved until |R|
    falls. Returns (x, converged)."""
    n = x0.size
    eye = 1j * stx._H * np.eye(n)
    x = x0.copy()
    with np.errstate(all="ignore"):
        for _ in range(maxit):
            F = residual(su, lo, x[None, :] + eye)
            R, J = F[0].real, np.imag(F).T / stx._H
            err = float(np.max(np.abs(R)))
            if not np.isfinite(err):
                return x, False
            if err <= tol:
                return x, True
            try:
                dx = np.linalg.solve(J, -R)
            except np.linalg.LinAlgError:
                return x, False
            t = 1.0
            while t > 1e-3:
                xt = x + t * dx
                Rt = residual(su, lo, xt[None])[0]
                if np.all(np.isfinite(Rt)) and float(np.max(np.abs(Rt))) < err:
                    break
                t *= 0.5
            else:
                return x, False
            x = xt
            if float(np.max(np.abs(Rt))) <= tol:
                return x, True
    return x, False


def _root(su, lo, x0, tol):
    """Newton (:func:`_newton`) from ``x0``, then MINPACK's hybr when it fails."""
    from scipy.optimize import root

    x, ok = _newton(su, lo, x0, tol)
    if ok:
        return x, ok

    def fun(y):
        return residual(su, lo, (x0 + y)[None])[0]

    def jac(y):
        return stx.jacobian(lambda X: residual(su, lo, X), x0 + y)

    with np.errstate(all="ignore"):
        res = root(fun, np.zeros_like(x0), jac=jac, method="hybr", options={"xtol": 1e-14})
        x = x0 + res.x
        ok = bool(np.all(np.isfinite(x))) and float(np.max(np.abs(fun(res.x)))) <= tol
    return x, ok


def scaled(lo: Loads, t: float) -> Loads:
    lays = tuple(dataclasses.replace(l, F=l.F * t, M=l.M * t) for l in lo.lays)
    return dataclasses.replace(lo, F=lo.F * t, M=lo.M * t, lays=lays)


def solve_x(su: Setup, lo: Loads, tol: float = 1e-11, min_step: float = 1e-3, start=None) -> np.ndarray:
    """The stacked unknowns at equilibrium (``start``: unknowns of a nearby solve tried first).
    Raises :class:`statics.EquilibriumLost` (its ``state`` None) below ``min_step`` of the load."""
    x = unloaded_x(su)
    if not (np.any(lo.F) or np.any(lo.M)):
        return x
    if start is not None and np.shape(start) == x.shape:
        xs, ok = _root(su, lo, np.asarray(start, float), tol)
        if ok:
            return xs
    xs, ok = _root(su, lo, x, tol)
    if ok:
        return xs
    done, step = 0.0, 0.25
    while done < 1.0:
        target = min(1.0, done + step)
        xs, ok = _root(su, scaled(lo, target), x, tol)
        if ok:
            x, done = xs, target
            step *= 1.5
        else:
            step /= 2
            if step < min_step:
                raise stx.EquilibriumLost(done, None)
    return x

