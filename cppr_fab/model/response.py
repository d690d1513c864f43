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

from cppr_fab.model import compliance as cp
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


def respond(design, ch: stx.Chain, case: ld.LoadCase, start: stx.Loaded | None = None) -> Response:
    """Solve ``case`` on chain ``ch`` of ``design`` (module docstring; ``start`` as in
    :func:`statics.solve`). Raises :class:`statics.EquilibriumLost` or ValueError as :func:`statics.solve`."""
    st = stx.solve(ch, case, start=start)
    un = stx.solve(ch, ld.LoadCase())
    lay = stx.layout(ch, case)
    r, ex, t, _ = cp.element_frames(st)
    s_mid = ch.starts[ch.elem] + 0.5 * ch.lengths[ch.elem]
    P = lay.s.size
    pts = stx.geometry(ch, st.kappa_o[None], np.array([st.tau - ch.tau0]), stx.place(ch, lay))
    rp = np.stack([pts.xp[0], np.zeros(P), pts.zp[0]], axis=-1)
    Fo = np.zeros((P, 3))
    Fo[:, 1] = lay.F[:, 1]
    Mo = lay.M * np.array([1.0, 0.0, 1.0])
    distal = lay.s[None, :] > s_mid[:, None]  # (E, P)
    m = np.einsum("ep,epi->ei", distal, np.cross(rp[None, :, :] - r[:, None, :], Fo[None]) + Mo[None])
    n = ch.pairs.n
    EIx = torsion.out_of_plane_EI(design)[ch.notch]
    GJ = torsion.pair_GJ(design)[ch.notch]
    l = ch.lengths[ch.elem]
    mx, mz = np.sum(m * ex, axis=-1), np.sum(m * t, axis=-1)
    dphi = (l * mx / EIx)[:, None] * ex + (l * mz / GJ)[:, None] * t  # (E, 3) element rotations
    tip_p = np.array([st.tip[0], 0.0, st.tip[1]])
    d_tip = np.sum(np.cross(dphi, tip_p[None, :] - r), axis=0)
    rot = dphi.sum(axis=0) + np.array([0.0, st.tip[2] - un.tip[2], 0.0])
    eps_out = np.zeros(n)
    np.maximum.at(eps_out, ch.notch, np.abs(mx) * torsion.out_of_plane_strain_per_moment(design)[ch.notch])
    twist = np.zeros(n)
    np.add.at(twist, ch.notch, l * mz / GJ)
    th = st.tip[2]
    d0 = np.array([np.sin(th), 0.0, np.cos(th)])
    direction = d0 + np.cross(dphi.sum(axis=0), d0)
    tip = tip_p + d_tip
    return Response(state=st, unloaded=un, tip=tip, direction=direction / np.linalg.norm(direction),
                    deflection=tip - np.array([un.tip[0], 0.0, un.tip[1]]), rotation=rot, tau=st.tau,
                    strain=st.strain + eps_out, strain_out=eps_out, twist=twist, reaction=st.reaction)
