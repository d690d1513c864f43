"""A robot's full response to a load case: the loaded statics of :mod:`robot_loads` (nonlinear in
every pair's plane) plus the linear out-of-plane bending and torsion about it (docs/loads.md,
"Robots under load"), and what the commands report: the loaded tip and direction, the deflection
against the unloaded pose, each segment's τ and twist, every notch's peak strain, the base reaction.

Springs (as :mod:`robot_statics`, generalised from a tip wrench to every load): each element of
pair k turns about its local x by l m_x / (E I_sym + EI_t(ψ + π/2)) under the moment m of every load
distal to it; a torque is carried by the tubes of the segment the load rides on — their own notches
(l / G J of the pair) and their transmission cells (:func:`robot_statics.pattern_GJ`) wherever the
pattern lies (along the earlier pairs and its own base piece beyond the earlier pair's tip); uncut
stretches are rigid. Each small rotation moves everything distal rigidly. Base frame, mm, N, N·mm, rad.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from cppr_fab.model import loads as ld
from cppr_fab.model import robot_loads as rl
from cppr_fab.model import robot_statics as rs
from cppr_fab.model import statics as stx
from cppr_fab.model import torsion


@dataclass(frozen=True)
class Response:
    """A robot's loaded equilibrium, base frame. ``tip`` (3,) mm and ``direction`` (3,) of the loaded
    tip, ``deflection`` (3,) against the unloaded tip (mm), ``rotation`` (3,) of the tip frame (rad);
    per segment: ``states`` (:class:`statics.Loaded`, in its own frame G_k), ``tau`` (K,) N,
    ``twist`` (K,) rad (its tubes' torsion, from their rotation input to their tip), ``strain`` (K,)
    arrays (n_k,) peak strain per notch (in plane + out of plane, as :mod:`response`);
    ``reaction`` (6,) N, N·mm that the base exerts, about the base origin."""

    setup: rl.Setup
    x: np.ndarray
    tip: np.ndarray
    direction: np.ndarray
    unloaded_tip: np.ndarray
    unloaded_direction: np.ndarray
    deflection: np.ndarray
    rotation: np.ndarray
    states: tuple
    tau: np.ndarray
    twist: np.ndarray
    strain: tuple
    reaction: np.ndarray


def _points(ch, xi, piece, frac, s, R, o, lay):
    """Base-frame positions and local x axes, tangents of points on chain pieces at arc ``s``, in
    the geometry the chain's loads ``lay`` stretch (as :func:`response.out_of_plane` places its
    element midpoints, so a one-segment robot is the single pair's response)."""
    n, P = np.size(piece), lay.s.size
    s_all = np.concatenate([lay.s, np.asarray(s, float)])
    order = np.argsort(s_all, kind="stable")
    back = np.argsort(order)
    both = ld.Layout(piece=np.concatenate([lay.piece, np.asarray(piece)])[order],
                     frac=np.concatenate([lay.frac, np.asarray(frac, float)])[order], s=s_all[order],
                     F=np.concatenate([lay.F, np.zeros((n, 3))])[order], M=np.zeros((P + n, 3)))
    ko = np.zeros(ch.E)
    ko[ch.free] = xi[:-1]
    g = stx.geometry(ch, ko[None], xi[-1:], stx.place(ch, both))
    th = g.thp[0][back][P:]
    z = np.zeros(n)
    loc = np.stack([g.xp[0][back][P:], z, g.zp[0][back][P:]], axis=-1)
    ex = np.stack([np.cos(th), z, -np.sin(th)], axis=-1) @ R.T
    t = np.stack([np.sin(th), z, np.cos(th)], axis=-1) @ R.T
    return loc @ R.T + o, ex, t


def _springs(su: rl.Setup, xs, Rs, os, lays):
    """The linear out-of-plane and torsion springs (module docstring): per spring its position r,
    axis a, compliance w (rad per N·mm), chain, chain arc s, the segment whose loads it carries
    (−1: bending, every load distal to it) and, for bending, the strain per N·mm of each element."""
    out = []
    pats = [(j, s.pattern, rs.pattern_GJ(s.design, s.pattern)) for j, s in enumerate(su.rr.segments)
            if s.pattern is not None]
    for i, (ch, xi, seg) in enumerate(zip(su.chains, xs, su.rr.segments)):
        d = seg.design
        R, o = Rs[i], os[i]
        s_mid = ch.starts[ch.elem] + 0.5 * ch.lengths[ch.elem]
        r, ex, t = _points(ch, xi, ch.elem, np.full(ch.E, 0.5), s_mid, R, o, lays[i])
        l = ch.lengths[ch.elem]
        EIx = torsion.out_of_plane_EI(d)[ch.notch]
        for c in seg.couplings:
            EIx = EIx + c.EI(su.theta[i] - su.theta[c.k] + np.pi / 2, su.q[c.k:c.k + 1], su.q[i:i + 1])[0][ch.notch]
        EIp = torsion.out_of_plane_EI(d)[ch.notch]
        spm = torsion.out_of_plane_strain_per_moment(d)[ch.notch] * EIp / EIx
        out.append((r, ex, l / EIx, i, s_mid, -1, spm))
        out.append((r, t, l / torsion.pair_GJ(d)[ch.notch], i, s_mid, i, None))
        for j, pat, GJ in pats:
            if j < i:
                continue
            if j > i:
                cov = ((s_mid >= pat.s_start) & (s_mid <= pat.s_end)).astype(float)
                out.append((r, t, l * cov / GJ, i, s_mid, j, None))
            rig = np.flatnonzero(~ch.is_elem)
            start, end = ch.starts[rig].copy(), ch.starts[rig] + ch.lengths[rig]
            if i > 0:
                start[0] = min(max(start[0], float(su.arc[i - 1])), end[0])
            if j == i:
                rig, start, end = rig[:1], start[:1], end[:1]
            over = np.clip(np.minimum(end, pat.s_end) - np.maximum(start, pat.s_start), 0.0, None)
            mid = np.where(over > 0, 0.5 * (np.maximum(start, pat.s_start) + np.minimum(end, pat.s_end)), start)
            frac = np.clip((mid - ch.starts[rig]) / np.maximum(ch.lengths[rig], 1e-300), 0, 1)
            rr_, _, tr = _points(ch, xi, rig, frac, mid, R, o, lays[i])
            out.append((rr_, tr, over / GJ, i, mid, j, None))
    return out



def respond(su: rl.Setup, case: ld.LoadCase, start=None) -> Response:
    """Solve ``case`` on the robot at ``su`` (module docstring; ``start`` unknowns of a nearby solve).
    Raises :class:`statics.EquilibriumLost` or ValueError as :func:`robot_loads.solve_x` /
    :func:`robot_loads.loads`."""
    from scipy.spatial.transform import Rotation

    lo = rl.loads(su, case)
    x = rl.solve_x(su, lo, start=start)
    fr = rl.frames(su, lo, x[None])
    fr0 = rl.frames(su, rl.scaled(lo, 0.0), rl.unloaded_x(su)[None])
    Ms = rl.moments(su, lo, fr)
    xs = rl.split(su, x)
    Rs, os = [R[0] for R in fr.R], [o[0] for o in fr.o]
    K = len(su.chains)
    lays = [dataclasses.replace(lo.lays[i], F=fr.F_loc[i][0], M=Ms[i][0]) for i in range(len(su.chains))]
    states = [stx._state(ch, lays[i], xs[i], 1.0) for i, ch in enumerate(su.chains)]
    P = lo.s.size
    rp = np.zeros((P, 3))
    for i in range(K):
        own = lo.index[i] >= 0
        rp[lo.index[i][own]] = fr.r[i][0][own]
    tip_p, Rt = fr.o_tip[-1][0], fr.R_tip[-1][0]
    d_tip, rot = np.zeros(3), np.zeros(3)
    twist = np.zeros(K)
    eps_out = [np.zeros(c.pairs.n) for c in su.chains]
    for r, a, w, i, s, carries, spm in _springs(su, xs, Rs, os, lays):
        if carries < 0:
            mask = (lo.ride[None, :] > i) | ((lo.ride[None, :] == i) & (lo.s[None, :] > s[:, None]))
        else:
            mask = (lo.ride[None, :] == carries) & ((i < carries) | (lo.s[None, :] > s[:, None]))
        m = np.einsum("np,npk->nk", mask, np.cross(rp[None] - r[:, None], lo.F[None]) + lo.M[None])
        ma = np.sum(m * a, axis=-1)
        phi = w * ma
        dphi = phi[:, None] * a
        d_tip += np.sum(np.cross(dphi, tip_p[None] - r), axis=0)
        rot += dphi.sum(axis=0)
        if spm is None:
            twist[carries] += phi.sum()
        else:
            np.maximum.at(eps_out[i], su.chains[i].notch, np.abs(ma) * spm)
    d0 = Rt[:, 2]
    direction = d0 + np.cross(rot, d0)
    tip = tip_p + d_tip
    tip0 = fr0.o_tip[-1][0]
    rotation = Rotation.from_matrix(Rt @ fr0.R_tip[-1][0].T).as_rotvec() + rot
    force = lo.F.sum(axis=0)
    moment = (np.cross(rp, lo.F) + lo.M).sum(axis=0)
    return Response(setup=su, x=x, tip=tip, direction=direction / np.linalg.norm(direction), unloaded_tip=tip0,
                    unloaded_direction=fr0.R_tip[-1][0][:, 2], deflection=tip - tip0, rotation=rotation,
                    states=tuple(states), tau=np.array([s.tau for s in states]), twist=twist,
                    strain=tuple(s.strain + e for s, e in zip(states, eps_out)),
                    reaction=-np.concatenate([force, moment]))
