"""Tip compliance of a loaded segment: the 6 × 6 matrix, principal stiffnesses (docs/loads.md).

Order of the tip wrench and displacement, base frame: forces (Fx, Fy, Fz) N and moments (Mx, My, Mz)
N·mm against translations (mm) and rotations (rad); C is in mm/N, mm/(N·mm) = 1/N, rad/N and
rad/(N·mm) by block.

* **In plane** (x, z, rotation about y): the linearised statics of :mod:`statics` by the implicit
  function theorem, dX/dw = −(∂R/∂X)⁻¹ ∂R/∂w, every partial derivative by the complex step (exact
  to round-off; no finite differences).
* **Out of plane** (y, rotations about x and z): at a planar equilibrium the mirror symmetry y → −y
  decouples it from the in-plane response to first order. Each element bends about its local x axis
  with E_o I_sym,o + E_i I_sym,i (``sections.SectionProps.I_sym``, ∫y² dA: both centroids lie on
  y = 0, so no parallel-axis term) and twists with GJ_o + GJ_i (:mod:`torsion`); by virtual work
  C = Σ_e l_e Gᵀ_e diag(1/EI_x, 1/GJ) G_e, G_e the map from the tip wrench to the local moments at
  the element's midpoint. Rigid parts are rigid; the prestress of loads already applied (their
  geometric stiffness out of plane) is left out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cppr_fab.model import loads as ld
from cppr_fab.model import statics as stx
from cppr_fab.model import torsion

_H = stx._H
_IN = (0, 2, 4)  # Fx, Fz, My  ↔  x, z, θ_y
_OUT = (1, 3, 5)  # Fy, Mx, Mz  ↔  y, θ_x, θ_z


def _with_tip(lay: ld.Layout, S: float, piece: int) -> ld.Layout:
    """The layout plus a zero tip point (at the end, s = S) whose wrench the derivatives perturb."""
    return ld.Layout(piece=np.append(lay.piece, piece), frac=np.append(lay.frac, 1.0), s=np.append(lay.s, S),
                     F=np.vstack([lay.F, np.zeros(3)]), M=np.vstack([lay.M, np.zeros(3)]))


def _tip(ch, X, lay, F=None, M=None):
    """(B, 3) tip x, z, θ for unknowns X (B, N)."""
    B = X.shape[0]
    ko = np.zeros((B, ch.E), X.dtype)
    ko[:, ch.free] = X[:, :-1]
    g = stx.geometry(ch, ko, X[:, -1], lay, F)
    return np.stack([g.x[:, -1], g.z[:, -1], g.th[:, -1]], axis=-1)


def planar(state: stx.Loaded, case: ld.LoadCase = ld.LoadCase()) -> np.ndarray:
    """3 × 3 in-plane tip compliance d(x, z, θ)/d(Fx, Fz, My) at ``state`` (the solve of ``case``)."""
    ch = state.chain
    lay = stx.place(ch, _with_tip(stx.layout(ch, case), ch.length, ch.lengths.size - 1))
    x = state.x
    Jx = stx.jacobian(lambda X: stx.residual(ch, X, lay), x)
    F = np.broadcast_to(lay.lay.F, (3,) + lay.lay.F.shape).astype(complex)
    M = np.broadcast_to(lay.lay.M, (3,) + lay.lay.M.shape).astype(complex)
    F[0, -1, 0] += 1j * _H
    F[1, -1, 2] += 1j * _H
    M[2, -1, 1] += 1j * _H
    X = np.broadcast_to(x, (3, x.size))
    Jw = np.imag(stx.residual(ch, X, lay, F, M)).T / _H  # (N, 3)
    dX = -np.linalg.solve(Jx, Jw)
    Tx = stx.jacobian(lambda Xb: _tip(ch, Xb, lay), x)  # (3, N)
    Tw = np.imag(_tip(ch, X.astype(complex), lay, F, M)).T / _H
    return Tx @ dX + Tw


def element_frames(state: stx.Loaded):
    """Element midpoints r (E, 3), local x axes e_x and tangents t (E, 3) in the base frame at a
    planar ``state``, and the piece-start headings."""
    ch = state.chain
    lay = ld.Layout(piece=ch.elem, frac=np.full(ch.E, 0.5), s=ch.starts[ch.elem] + 0.5 * ch.lengths[ch.elem],
                    F=np.zeros((ch.E, 3)), M=np.zeros((ch.E, 3)))
    g = stx.geometry(ch, state.kappa_o[None], np.array([state.tau - ch.tau0]), stx.place(ch, lay))
    th = g.thp[0]
    r = np.stack([g.xp[0], np.zeros(ch.E), g.zp[0]], axis=-1)
    ex = np.stack([np.cos(th), np.zeros(ch.E), -np.sin(th)], axis=-1)
    t = np.stack([np.sin(th), np.zeros(ch.E), np.cos(th)], axis=-1)
    return r, ex, t, g.th[0]


def out_of_plane(state: stx.Loaded, design) -> np.ndarray:
    """6 × 6 out-of-plane part (virtual work, module docstring): only its (y, θx, θz) block is non-zero."""
    ch = state.chain
    r, ex, t, _ = element_frames(state)
    tip = np.array([state.tip[0], 0.0, state.tip[1]])
    EIx = torsion.out_of_plane_EI(design)[ch.notch]
    GJ = torsion.pair_GJ(design)[ch.notch]
    l = ch.lengths[ch.elem]
    C = np.zeros((6, 6))
    for axis, stiff in ((ex, EIx), (t, GJ)):
        # local moment about ``axis`` of a unit tip wrench: a·(arm × F + M) = F·(a × arm) + a·M
        arm = tip[None, :] - r
        G = np.concatenate([np.cross(axis, arm), axis], axis=-1)  # (E, 6)
        C += np.einsum("e,ei,ej->ij", l / stiff, G, G)
    keep = np.zeros((6, 6), bool)
    keep[np.ix_(_OUT, _OUT)] = True
    return np.where(keep, C, 0.0)


@dataclass(frozen=True)
class Stiffness:
    """Tip compliance (6 × 6) and the translational principal stiffnesses (N/mm, ascending) with their
    unit directions (3, 3), columns, base frame."""

    C: np.ndarray
    k_principal: np.ndarray
    directions: np.ndarray


def principal(C: np.ndarray) -> Stiffness:
    """A 6 × 6 tip compliance with its principal translational stiffnesses: the eigenvalues of the
    inverse of the symmetric part of its 3 × 3 translational block (N/mm, softest first), and their
    unit directions (columns)."""
    Ct = C[:3, :3]
    w, v = np.linalg.eigh(0.5 * (Ct + Ct.T))
    k = 1.0 / w
    order = np.argsort(k)
    return Stiffness(C=C, k_principal=k[order], directions=v[:, order])


def tip_axes(theta: float) -> dict[str, np.ndarray]:
    """The tip frame's x, y, z axes in the base frame for a planar tip heading ``theta`` (rad, in
    the x–z plane, from +z toward +x)."""
    return {"x": np.array([np.cos(theta), 0.0, -np.sin(theta)]), "y": np.array([0.0, 1.0, 0.0]),
            "z": np.array([np.sin(theta), 0.0, np.cos(theta)])}


def compliance(state: stx.Loaded, design, case: ld.LoadCase = ld.LoadCase()) -> Stiffness:
    """The 6 × 6 tip compliance at ``state`` (module docstring) and its principal translational
    stiffnesses (:func:`principal`)."""
    C = out_of_plane(state, design)
    C[np.ix_(_IN, _IN)] = planar(state, case)
    return principal(C)
