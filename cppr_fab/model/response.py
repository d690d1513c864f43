"""A segment's full response to a load case: the planar solve plus the linear out-of-plane part.

In plane (x, z, rotation about y) the loaded equilibrium of :mod:`statics` is exact for the
discretised model. Out of plane (Fy, Mx, Mz of the loads) the response is linear about that
planar equilibrium (:mod:`compliance`): every element bends about its local x axis by
l·m_x / EI_x and twists by l·m_z / GJ (:mod:`torsion`), m the moment of the distal loads'
out-of-plane parts about its midpoint; the tip moves by the sum of those small rotations. The
peak strain of each notch adds the out-of-plane bending strain to the in-plane edge strain
(eqs 16–17), which is conservative (they peak at different fibres). Shear strain from torsion is
not added. Base frame, mm, N, N·mm, rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cppr_fab.model import loads as ld
from cppr_fab.model import statics as stx
from cppr_fab.model import torsion


@dataclass(frozen=True)
class Response:
    """``tip`` (3,) mm and ``direction`` (3,) unit tip axis of the loaded robot; ``deflection`` (3,)
    against the unloaded tip, mm; ``rotation`` (3,) small rotation of the tip frame, rad (the in-plane
    part exact); ``strain`` (n,) peak strain per notch; ``strain_out`` (n,) its out-of-plane part;
    ``twist`` (n,) each notch's twist, rad; ``reaction`` (6,) N, N·mm at the base origin."""

    state: stx.Loaded
    unloaded: stx.Loaded
    tip: np.ndarray
    direction: np.ndarray
    deflection: np.ndarray
    rotation: np.ndarray
    tau: float
    strain: np.ndarray
    strain_out: np.ndarray
    twist: np.ndarray
    reaction: np.ndarray


@dataclass(frozen=True)
class OutOfPlane:
    """The linear out-of-plane response about a batch B of planar states (module docstring):
    ``strain`` (B, n) peak out-of-plane bending strain per notch, ``twist`` (B, n) rad, ``tip``
    (B, 3) the planar tip (mm), ``d_tip`` (B, 3) its out-of-plane displacement (mm) and ``rot``
    (B, 3) the sum of the element rotations (rad)."""

    strain: np.ndarray
    twist: np.ndarray
    tip: np.ndarray
    d_tip: np.ndarray
    rot: np.ndarray


def section_stiffness(design) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(n,) each notch pair's out-of-plane EI_x (N·mm²), GJ (N·mm²) and peak strain per N·mm of
    out-of-plane moment (:mod:`torsion`)."""
    return (torsion.out_of_plane_EI(design), torsion.pair_GJ(design), torsion.out_of_plane_strain_per_moment(design))


def out_of_plane(design, ch: stx.Chain, ko: np.ndarray, dtau: np.ndarray, lay: ld.Layout, F: np.ndarray,
                 M: np.ndarray, props=None) -> OutOfPlane:
    """:class:`OutOfPlane` for element curvatures κ_o (B, E), tension changes Δτ (B,) and the
    layout's loads overridden by ``F``, ``M`` (B, P, 3) N and N·mm (vectorised over B); ``props``
    :func:`section_stiffness` of ``design`` when already at hand."""
    B, P, E = ko.shape[0], lay.s.size, ch.E
    s_mid = ch.starts[ch.elem] + 0.5 * ch.lengths[ch.elem]
    # the load points and the element midpoints (carrying no load) in one deformed geometry
    # (sorted by arc length, as statics.place needs to sum the loads distal to each piece)
    s_all = np.concatenate([lay.s, s_mid])
    order = np.argsort(s_all, kind="stable")
    back = np.argsort(order)
    both = ld.Layout(piece=np.concatenate([lay.piece, ch.elem])[order],
                     frac=np.concatenate([lay.frac, np.full(E, 0.5)])[order], s=s_all[order],
                     F=np.zeros((P + E, 3)), M=np.zeros((P + E, 3)))
    Fb = np.concatenate([F, np.zeros((B, E, 3))], axis=1)[:, order]
    g = stx.geometry(ch, ko, dtau, stx.place(ch, both), Fb)
    zero = np.zeros((B, P + E))
    pts = np.stack([g.xp, zero, g.zp], axis=-1)[:, back]
    rp, r = pts[:, :P], pts[:, P:]
    th = g.thp[:, back][:, P:]
    ex = np.stack([np.cos(th), np.zeros_like(th), -np.sin(th)], axis=-1)
    t = np.stack([np.sin(th), np.zeros_like(th), np.cos(th)], axis=-1)
    Fo = F * np.array([0.0, 1.0, 0.0])
    Mo = M * np.array([1.0, 0.0, 1.0])
    distal = (lay.s[None, :] > s_mid[:, None]).astype(float)  # (E, P)
    arm = rp[:, None, :, :] - r[:, :, None, :]  # (B, E, P, 3)
    m = np.einsum("ep,bepi->bei", distal, np.cross(arm, Fo[:, None]) + Mo[:, None])
    EIx, GJ, spm = section_stiffness(design) if props is None else props
    EIx, GJ, spm = EIx[ch.notch], GJ[ch.notch], spm[ch.notch]
    l = ch.lengths[ch.elem]
    mx, mz = np.sum(m * ex, axis=-1), np.sum(m * t, axis=-1)
    dphi = (l * mx / EIx)[..., None] * ex + (l * mz / GJ)[..., None] * t  # (B, E, 3) element rotations
    tip = np.stack([g.x[:, -1], np.zeros(B), g.z[:, -1]], axis=-1)
    d_tip = np.sum(np.cross(dphi, tip[:, None, :] - r), axis=1)
    n = ch.pairs.n
    strain = np.max((np.abs(mx) * spm).reshape(B, n, ch.k), axis=-1)
    twist = np.sum((l * mz / GJ).reshape(B, n, ch.k), axis=-1)
    return OutOfPlane(strain=strain, twist=twist, tip=tip, d_tip=d_tip, rot=dphi.sum(axis=1))


def respond(design, ch: stx.Chain, case: ld.LoadCase, start: stx.Loaded | None = None) -> Response:
    """Solve ``case`` on chain ``ch`` of ``design`` (module docstring; ``start`` as in
    :func:`statics.solve`). Raises :class:`statics.EquilibriumLost` or ValueError as :func:`statics.solve`."""
    st = stx.solve(ch, case, start=start)
    un = stx.solve(ch, ld.LoadCase())
    lay = stx.layout(ch, case)
    o = out_of_plane(design, ch, st.kappa_o[None], np.array([st.tau - ch.tau0]), lay, lay.F[None], lay.M[None])
    rot = o.rot[0] + np.array([0.0, st.tip[2] - un.tip[2], 0.0])
    th = st.tip[2]
    d0 = np.array([np.sin(th), 0.0, np.cos(th)])
    direction = d0 + np.cross(o.rot[0], d0)
    tip = o.tip[0] + o.d_tip[0]
    return Response(state=st, unloaded=un, tip=tip, direction=direction / np.linalg.norm(direction),
                    deflection=tip - np.array([un.tip[0], 0.0, un.tip[1]]), rotation=rot, tau=st.tau,
                    strain=st.strain + o.strain[0], strain_out=o.strain[0], twist=o.twist[0], reaction=st.reaction)
