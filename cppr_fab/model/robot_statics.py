"""Tip compliance of a multi-segment robot at a joint set, linear about the unloaded pose
(docs/loads.md, "Robots"; multisegment.md for the frames and the coupling).

A tip wrench on the distal pair m reaches every proximal pair k through the tubes that run inside
it: in pair k's notches the later segments' tubes share its curvature (the coupled eq 7,
``EI_t``), so the bending moment there is carried by pair k and the transmission together, and the
whole robot is a chain of serial springs:

* **in plane of pair k** (its x–z plane, frame F_k): pair k's own 3 × 3 planar compliance at its tip
  (:func:`compliance.planar` on its coupled chain, the actuation constraint included), applied to
  the robot-tip wrench carried to pair k's tip, its tip motion carried rigidly to the robot tip;
* **out of plane of pair k**: each element bends about its local x with E_o I_sym,o + E_i I_sym,i of
  the pair plus the transmission's EI in that direction (``Coupling.EI`` at ψ + π/2);
* **torsion**: the tubes are not bonded except at their own tips and turn freely in each other's
  bore, so a torque about the local axis anywhere proximal to pair m is carried by pair m's tubes
  alone — through its own notches (G J of the notch pair, :mod:`torsion`) and every cell of its
  transmission (:func:`pattern_GJ`: the two bridges' Saint-Venant twist plus their fixed-guided
  bending, shear and root rotation, in series with the rings' in-plane bending between bridges,
  :mod:`transmission_torsion`).
  Rigid, uncut stretches are torsionally rigid, as they are in bending (the paper's rigid parts).
Units: mm, N, N·mm, rad.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from cppr_fab.model import compliance as cp
from cppr_fab.model import kinematics as kin
from cppr_fab.model import loads as ld
from cppr_fab.model import statics as stx
from cppr_fab.model import torsion
from cppr_fab.model import transmission as tx
from cppr_fab.model import transmission_torsion as tt
from cppr_fab.model.robot import ResolvedRobot, pairs_at


def cell_J(tube, cut: str, g: float) -> float:
    """Saint-Venant torsion constant of one transmission cell of a tube (two equal opposite cuts of
    size g), mm⁴: two open bridges, J = 2 b t³ / 3 with b = r_m (π − 2β) each (circles; β from
    :func:`transmission.cut_half_angle`); square and hexagonal tubes: the midline a single cut keeps,
    less what the opposite cut removes."""
    t = tube.wall
    if g == 0:
        return torsion.closed_J(tube.section)
    return _bridge_width(tube, cut, g) * 2.0 * t**3 / 3.0


def _bridge_width(tube, cut: str, g: float) -> float:
    """Midline width of one of a cell's two bridges, mm."""
    t = tube.wall
    if tube.section.shape == "circle":
        beta = float(tx.cut_half_angle(tube, cut, g))
        return (tube.od / 2 - t / 2) * max(math.pi - 2.0 * beta, 0.0)
    full = float(torsion.kept_midline(tube.section, "flat", 0.0))
    kept = float(torsion.kept_midline(tube.section, "flat", g))
    return max(full - 2.0 * (full - kept), 0.0) / 2.0


def cell_torsional_stiffness(tube, cut: str, g: float, h: float) -> float:
    """Torque per twist of one cell of length h (two opposite cuts), N·mm/rad: the two bridges'
    Saint-Venant twist G J / h in parallel with the couple they carry as fixed-guided beams of depth
    b (tangential) and thickness t at the midline radius r_m — bending h³/(E t b³), shear h/(G t b)
    and their roots' rotation (:func:`transmission_torsion.bridge_compliance`). The rings' flexure
    is in :func:`pattern_GJ`."""
    if g == 0:
        return torsion.shear_modulus(tube.E) * torsion.closed_J(tube.section) / h
    return 1.0 / tt.bridge_compliance(tube, _bridge_width(tube, cut, g), cell_J(tube, cut, g), h)


def tube_pattern_GJ(tube, cut: str, g: float, h: float, gap: float, step: float) -> float:
    """Equivalent G J (torque × length / twist) of one tube's transmission, N·mm²: a period's cell
    and ring in series (:func:`transmission_torsion.period_compliance`: the bridges, their roots and
    the ring's in-plane bending between bridges turned by the step), averaged over h + gap."""
    G = torsion.shear_modulus(tube.E)
    if g == 0:
        return G * torsion.closed_J(tube.section)
    c = tt.period_compliance(tube, _bridge_width(tube, cut, g), cell_J(tube, cut, g), h, gap, step)
    return (h + gap) / c


def pattern_GJ(design, pattern: tx.Pattern) -> float:
    """Equivalent G J of both tubes' transmission (:func:`tube_pattern_GJ` each, in parallel), N·mm²."""
    return sum(tube_pattern_GJ(tube, pattern.cut, g, pattern.h, pattern.gap, pattern.step)
               for tube, g in ((design.outer, pattern.g_outer), (design.inner, pattern.g_inner)))


def _frame_pts(F, x, z, th, b):
    """Chain points (x, z − b, heading θ) of a segment in its frame F (4 × 4) to the base frame:
    positions (P, 3), local x axes and tangents (P, 3)."""
    R, o = F[:3, :3], F[:3, 3]
    zero = np.zeros_like(x)
    r = np.stack([x, zero, z - b], axis=-1) @ R.T + o
    ex = np.stack([np.cos(th), zero, -np.sin(th)], axis=-1) @ R.T
    t = np.stack([np.sin(th), zero, np.cos(th)], axis=-1) @ R.T
    return r, ex, t


def _transport(arm):
    """6 × 6 map of a wrench at point B to the same wrench at point A, arm = B − A (base frame)."""
    T = np.eye(6)
    a = np.asarray(arm, float)
    T[3:, :3] = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return T


def robot_compliance(rr: ResolvedRobot, z0: float, q, theta, k: int = stx.DEFAULT_K) -> np.ndarray:
    """6 × 6 tip compliance (module docstring) of the robot at one joint set (q, θ per segment, mm
    and rad), base frame, order (x, y, z, rx, ry, rz) against (Fx, Fy, Fz, Mx, My, Mz)."""
    q = np.asarray(q, float)
    theta = np.asarray(theta, float)
    pose = kin.forward(rr, kin.joints(z0, q, theta))
    tip = pose.tip[0, :3, 3]
    m = rr.m
    C = np.zeros((6, 6))
    last = rr.segments[-1]
    pat = last.pattern
    GJ_t = pattern_GJ(last.design, pat) if pat is not None else None
    for i, seg in enumerate(rr.segments):
        d = seg.design
        p = pairs_at(seg, i, theta[None, :], q[None, :])  # as kinematics.forward: the cuts where q puts them
        if p.EI_t is not None:
            p = dataclasses.replace(p, EI_t=np.asarray(p.EI_t)[0])
        ch = stx.chain(d, float(q[i]), k=k, pairs=p)
        st = stx.solve(ch, ld.LoadCase())
        F = pose.bases[0, i]
        R = F[:3, :3]
        b = d.base_length
        # in plane: the pair's own planar compliance at its tip, in its frame (x, z, θ_y)
        Cin = cp.planar(st)
        p_i = pose.tips[0, i, :3, 3]
        W = _transport(tip - p_i)  # robot-tip wrench → the same wrench at pair i's tip
        Rb = np.zeros((6, 6))
        Rb[:3, :3] = Rb[3:, 3:] = R.T  # base-frame components → F_i's
        sel = np.zeros((3, 6))
        sel[0, 0] = sel[1, 2] = sel[2, 4] = 1.0  # (Fx, Fz, My) of F_i
        A = sel @ Rb @ W  # (3, 6): robot-tip wrench → pair i's in-plane wrench
        C += A.T @ Cin @ A  # the motion back to the robot tip is the transpose map (virtual work)
        # out of plane and torsion of every notch element
        lay = ld.Layout(piece=ch.elem, frac=np.full(ch.E, 0.5), s=ch.starts[ch.elem] + 0.5 * ch.lengths[ch.elem],
                        F=np.zeros((ch.E, 3)), M=np.zeros((ch.E, 3)))
        g = stx.geometry(ch, st.kappa_o[None], np.zeros(1), stx.place(ch, lay))
        r, ex, t = _frame_pts(F, g.xp[0], g.zp[0], g.thp[0], b)
        l = ch.lengths[ch.elem]
        EIx = torsion.out_of_plane_EI(d)[ch.notch]
        for c in seg.couplings:
            EIx = EIx + c.EI(theta[i] - theta[c.k] + np.pi / 2, q[c.k:c.k + 1], q[i:i + 1])[0][ch.notch]
        comp = [(r, ex, l / EIx)]
        if i == m - 1:
            comp.append((r, t, l / torsion.pair_GJ(d)[ch.notch]))
        elif GJ_t is not None:
            comp.append((r, t, l * _covered(pat, lay.s) / GJ_t))
        if GJ_t is not None:
            # pair m's transmission cells on this chain's straight pieces (the torque is constant along
            # a straight piece); a chain's base piece only beyond the previous pair's tip, where it is
            # the robot's own path (multisegment.md: F_k = F_tip,k−1 Rz Tz(b_k − S_k−1))
            rig = np.flatnonzero(~ch.is_elem)
            start, end = ch.starts[rig], ch.starts[rig] + ch.lengths[rig]
            if i > 0:
                start[0] = min(max(start[0], float(pose.arc[0, i - 1])), end[0])
            if i == m - 1:
                rig, start, end = rig[:1], start[:1], end[:1]
            over = np.clip(np.minimum(end, pat.s_end) - np.maximum(start, pat.s_start), 0.0, None)
            mid = np.where(over > 0, 0.5 * (np.maximum(start, pat.s_start) + np.minimum(end, pat.s_end)), start)
            rl = ld.Layout(piece=rig, frac=np.clip((mid - ch.starts[rig]) / np.maximum(ch.lengths[rig], 1e-300), 0, 1),
                           s=mid, F=np.zeros((rig.size, 3)), M=np.zeros((rig.size, 3)))
            gr = stx.geometry(ch, st.kappa_o[None], np.zeros(1), stx.place(ch, rl))
            r_rig, _, t_rig = _frame_pts(F, gr.xp[0], gr.zp[0], gr.thp[0], b)
            comp.append((r_rig, t_rig, over / GJ_t))
        for pos, axis, w in comp:
            C += _virtual(tip, pos, axis, w)
    return C


def _covered(pat: tx.Pattern, s) -> np.ndarray:
    """1 where arc length s lies inside the transmission pattern, else 0."""
    return ((s >= pat.s_start) & (s <= pat.s_end)).astype(float)


def _virtual(tip, r, axis, w) -> np.ndarray:
    """Σ w Gᵀ G with G = [axis × (tip − r), axis]: the compliance of rotations about ``axis`` at r."""
    G = np.concatenate([np.cross(axis, tip[None, :] - r), axis], axis=-1)
    return np.einsum("e,ei,ej->ij", w, G, G)


def uncut_GJ(design) -> float:
    """G J of a segment's two uncut tubes, N·mm²."""
    return sum(torsion.shear_modulus(t.E) * torsion.closed_J(t.section) for t in (design.outer, design.inner))

