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
from cppr_fab.model import robot_batch as rb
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
    """Base-frame positions (C, n, 3) and local x axes, tangents of points on chain pieces at arc
    ``s`` (n,), in the geometry the chain's loads ``lay`` (F (C, P, 3)) stretch, for C cases at
    unknowns ``xi`` (C, N_k) with frames R (C, 3, 3), o (C, 3) (as :func:`response.out_of_plane`
    places its element midpoints, so a one-segment robot is the single pair's response)."""
    n, P, C = np.size(piece), lay.s.size, xi.shape[0]
    s_all = np.concatenate([lay.s, np.asarray(s, float)])
    order = np.argsort(s_all, kind="stable")
    back = np.argsort(order)
    F = np.concatenate([lay.F, np.zeros((C, n, 3))], axis=1)[:, order]
    both = ld.Layout(piece=np.concatenate([lay.piece, np.asarray(piece)])[order],
                     frac=np.concatenate([lay.frac, np.asarray(frac, float)])[order], s=s_all[order],
                     F=F[0], M=np.zeros((P + n, 3)))
    ko = np.zeros((C, ch.E))
    ko[:, ch.free] = xi[:, :-1]
    g = stx.geometry(ch, ko, xi[:, -1], stx.place(ch, both), F)
    sel = back[P:]
    return _in_base(g.xp[:, sel], g.zp[:, sel], g.thp[:, sel], R, o)


def _in_base(x, z, th, R, o):
    """Base-frame positions (C, n, 3), local x axes and tangents of chain-frame points x, z (mm) with
    heading θ (rad), all (C, n), in frames R (C, 3, 3), o (C, 3)."""
    y = np.zeros_like(th)
    loc = np.stack([x, y, z], axis=-1)
    ex = np.einsum("cnk,clk->cnl", np.stack([np.cos(th), y, -np.sin(th)], axis=-1), R)
    t = np.einsum("cnk,clk->cnl", np.stack([np.sin(th), y, np.cos(th)], axis=-1), R)
    return np.einsum("cnk,clk->cnl", loc, R) + o[:, None, :], ex, t


def constants(rr) -> list[dict]:
    """Per segment what its springs need that no joint set changes: out-of-plane EI and strain per
    N·mm (n,), the pair's GJ (n,) (:mod:`torsion`), and its transmission pattern's GJ (N·mm²)."""
    return [{"EI": torsion.out_of_plane_EI(s.design), "spm": torsion.out_of_plane_strain_per_moment(s.design),
             "GJ": torsion.pair_GJ(s.design),
             "pattern_GJ": None if s.pattern is None else rs.pattern_GJ(s.design, s.pattern)} for s in rr.segments]


def _midpoints(ch, geo, R, o):
    """Base-frame positions (C, E, 3), local x axes and tangents at every element's midpoint of a
    chain's deformed ``geo`` (C rows, :func:`statics.geometry`) in its frame R (C, 3, 3), o (C, 3)."""
    th = 0.5 * (geo.th[:, ch.elem] + geo.th[:, ch.elem + 1])  # an element turns uniformly
    return _in_base(geo.xm, geo.zm, th, R, o)


def _springs(st: rb.Stack, which, su: rl.Setup, xs, fr, lays, const):
    """The linear out-of-plane and torsion springs (module docstring) for I rows (row b: sample
    ``which[b]`` of ``st``; ``su`` :func:`robot_batch.rows` of them, ``fr`` their frames at the
    solution, ``const`` :func:`constants`): per spring the rows it is on (None: all), its position r
    and axis a (rows, n, 3), compliance w (n,) or (rows, n) (rad per N·mm), chain, chain arc s (n,), the
    segment whose loads it carries (−1: bending, every load distal to it) and, for bending, the
    strain per N·mm of each element (rows, n)."""
    out = []
    pats = [(j, s.pattern, const[j]["pattern_GJ"]) for j, s in enumerate(su.rr.segments) if s.pattern is not None]
    for i, (ch, xi, seg) in enumerate(zip(su.chains, xs, su.rr.segments)):
        R, o = fr.R[i], fr.o[i]
        s_mid = ch.starts[ch.elem] + 0.5 * ch.lengths[ch.elem]
        r, ex, t = _midpoints(ch, fr.geo[i], R, o)
        l = ch.lengths[ch.elem]
        EIp = const[i]["EI"][ch.notch]
        EIx = np.broadcast_to(EIp, (xi.shape[0], ch.E))
        for c in seg.couplings:
            EIx = EIx + c.EI(su.theta[:, i] - su.theta[:, c.k] + np.pi / 2, su.q[:, c.k], su.q[:, i])[:, ch.notch]
        spm = const[i]["spm"][ch.notch] * EIp / EIx
        out.append((None, r, ex, l / EIx, i, s_mid, -1, spm))
        out.append((None, r, t, l / const[i]["GJ"][ch.notch], i, s_mid, i, None))
        for j, pat, GJ in pats:
            if j < i:
                continue
            if j > i:
                cov = ((s_mid >= pat.s_start) & (s_mid <= pat.s_end)).astype(float)
                out.append((None, r, t, l * cov / GJ, i, s_mid, j, None))
            # the rigid pieces over the pattern; a later chain's base piece from the earlier pair's tip,
            # which each sample puts elsewhere
            for rows in ([None] if i == 0 else [np.flatnonzero(which == v) for v in np.unique(which)]):
                sel = slice(None) if rows is None else rows
                rig = np.flatnonzero(~ch.is_elem)
                start, end = ch.starts[rig].copy(), ch.starts[rig] + ch.lengths[rig]
                if i > 0:
                    start[0] = min(max(start[0], float(st.arc[which[rows[0]], i - 1])), end[0])
                if j == i:
                    rig, start, end = rig[:1], start[:1], end[:1]
                over = np.clip(np.minimum(end, pat.s_end) - np.maximum(start, pat.s_start), 0.0, None)
                mid = np.where(over > 0, 0.5 * (np.maximum(start, pat.s_start) + np.minimum(end, pat.s_end)), start)
                frac = np.clip((mid - ch.starts[rig]) / np.maximum(ch.lengths[rig], 1e-300), 0, 1)
                lay = dataclasses.replace(lays[i], F=lays[i].F[sel], M=lays[i].M[sel])
                rr_, _, tr = _points(ch, xi[sel], rig, frac, mid, R[sel], o[sel], lay)
                out.append((rows, rr_, tr, over / GJ, i, mid, j, None))
    return out


def respond(su: rl.Setup, case: ld.LoadCase, start=None) -> Response:
    """Solve ``case`` on the robot at ``su`` (module docstring; ``start`` unknowns of a nearby solve).
    Raises :class:`statics.EquilibriumLost` or ValueError as :func:`robot_loads.solve_x` /
    :func:`robot_loads.loads`."""
    lo = rl.loads(su, case)
    x = rl.solve_x(su, lo, start=start)
    return _responses(rb.stack([su]), np.zeros(1, int), _one(lo), x[None], constants(su.rr))[0]


def _one(lo: rl.Loads) -> rl.Loads:
    """A one-case :class:`robot_loads.Loads` as a several-row one of one row."""
    return rb.take(lo, np.newaxis)  # F[np.newaxis]: (P, 3) -> (1, P, 3)


def respond_many(setups, cases) -> list[list]:
    """Every case of ``cases`` at every set-up of ``setups`` (joint sets of one robot), solved together
    (:mod:`robot_batch`; an item its chord iteration does not settle by :func:`robot_loads.solve_x`
    alone): per set-up, per case its :class:`Response`, or None where the solve finds no static state
    (:class:`statics.EquilibriumLost`). ValueError as :func:`robot_loads.loads`."""
    setups = list(setups)
    out = [[None] * len(cases) for _ in setups]
    if not cases or not setups:
        return out
    const = constants(setups[0].rr)
    groups: dict = {}
    for k, su in enumerate(setups):
        groups.setdefault(rb.free_key(su), []).append(k)
    for idx in groups.values():
        st = rb.stack([setups[k] for k in idx])
        lo = rb.loads_many(st, cases)
        X, ok = rb.solve_many(st, lo)
        C = len(cases)
        for row in np.flatnonzero(~ok):
            su = st.setups[row // C]
            try:
                X[row] = rl.solve_x(su, rl.loads(su, cases[row % C]))
                ok[row] = True
            except stx.EquilibriumLost:
                pass
        got = np.flatnonzero(ok)
        if got.size:
            for row, r in zip(got, _responses(st, got // C, rb.take(lo, got), X[got], const)):
                out[idx[row // C]][row % C] = r
    return out


def _responses(st: rb.Stack, which, lo: rl.Loads, X, const) -> list[Response]:
    """The :class:`Response` of each of I rows: sample ``which[b]`` of ``st`` under the loads of row b
    of ``lo``, at its solved unknowns X[b]; ``const`` :func:`constants` of the robot."""
    from scipy.spatial.transform import Rotation

    which = np.asarray(which, int)
    I = X.shape[0]
    su = rb.rows(st, which)
    fr = rl.frames(su, lo, X)
    used, back = np.unique(which, return_inverse=True)
    fr0 = rl.frames(rb.rows(st, used), rl.scaled(rb.take(lo, np.zeros(used.size, int)), 0.0), st.x0[used])
    tip0, R0 = fr0.o_tip[-1][back], fr0.R_tip[-1][back]
    Ms = rl.moments(su, lo, fr)
    xs = rl.split(su, X)
    K = len(su.chains)
    lays = [dataclasses.replace(lo.lays[i], F=fr.F_loc[i], M=Ms[i]) for i in range(K)]
    states = list(zip(*[stx.states([st.setups[w].chains[i] for w in which], fr.geo[i], lays[i].F, lays[i].M, xs[i])
                        for i in range(K)]))
    P = lo.s.size
    rp = np.zeros((I, P, 3))
    for i in range(K):
        own = lo.index[i] >= 0
        rp[:, lo.index[i][own]] = fr.r[i][:, own]
    tip_p, Rt = fr.o_tip[-1], fr.R_tip[-1]
    d_tip, rot = np.zeros((I, 3)), np.zeros((I, 3))
    twist = np.zeros((I, K))
    eps_out = [np.zeros((I, c.pairs.n)) for c in su.chains]
    for rows, r, a, w, i, s, carries, spm in _springs(st, which, su, xs, fr, lays, const):
        sel = np.arange(I) if rows is None else rows
        if carries < 0:
            mask = (lo.ride[None, :] > i) | ((lo.ride[None, :] == i) & (lo.s[None, :] > s[:, None]))
        else:
            mask = (lo.ride[None, :] == carries) & ((i < carries) | (lo.s[None, :] > s[:, None]))
        F, M = lo.F[sel], lo.M[sel]
        m = np.einsum("np,cnpk->cnk", mask, np.cross(rp[sel][:, None] - r[:, :, None], F[:, None]) + M[:, None])
        ma = np.sum(m * a, axis=-1)
        phi = w * ma
        dphi = phi[..., None] * a
        d_tip[sel] += np.sum(np.cross(dphi, tip_p[sel][:, None] - r), axis=1)
        rot[sel] += dphi.sum(axis=1)
        if spm is None:
            twist[sel, carries] += phi.sum(axis=1)
        else:
            np.maximum.at(eps_out[i], (sel[:, None], su.chains[i].notch[None, :]), np.abs(ma) * spm)
    d0 = Rt[:, :, 2]
    direction = d0 + np.cross(rot, d0)
    tip = tip_p + d_tip
    rotation = Rotation.from_matrix(Rt @ np.swapaxes(R0, 1, 2)).as_rotvec() + rot
    force = lo.F.sum(axis=1)
    moment = (np.cross(rp, lo.F) + lo.M).sum(axis=1)
    unit = direction / np.linalg.norm(direction, axis=1, keepdims=True)
    return [Response(setup=st.setups[which[b]], x=X[b], tip=tip[b], direction=unit[b],
                     unloaded_tip=tip0[b], unloaded_direction=R0[b][:, 2], deflection=tip[b] - tip0[b],
                     rotation=rotation[b], states=tuple(states[b]), tau=np.array([s.tau for s in states[b]]),
                     twist=twist[b], strain=tuple(s.strain + e[b] for s, e in zip(states[b], eps_out)),
                     reaction=-np.concatenate([force[b], moment[b]])) for b in range(I)]
