"""Torsion of a transmission pattern by FEA, against the closed form (docs/loads.md, "Torsion").

The robot model gives each tube's transmission pattern (cells of two opposite cuts of size g and
length h, rings of width gap between them) the closed form of :mod:`cppr_fab.model.transmission_torsion`
— the bridges as fixed-guided beams with elastic roots, in series with the rings' in-plane bending
between bridges (:func:`robot_statics.tube_pattern_GJ`: GJ_eff, N·mm², torque × length / twist).

The FEA check: a straight run of ``cells`` consecutive cells of one tube of the pattern (the cut
axis of cell j at j·step, as the pattern turns), with half a gap of ring at each end, meshed as the
notch cells are (:mod:`cppr_fab.fea.meshing`: the stock section conforming to every cut edge,
swept along z, each layer leaving out the triangles its cell's two cuts remove) in P2 tetrahedra,
linear elasticity with the tube's E and ν = 0.33 (:data:`cppr_fab.model.torsion.NU`, the closed
form's). The face z = 0 is clamped, the face z = L turned as a rigid plane by 1 rad about the
axis (u_x = −y, u_y = x, u_z = 0); the torque T is read from the reactions on that face,
Σ (x R_y − y R_x). Away from the clamped ends the twist rate is the pattern's own: the mean
rotation φ(z) = Σ (x u_y − y u_x) / Σ (x² + y²) of the nodes on the mid-gap planes after the first
and before the last cell gives GJ_FEA = T Δz / Δφ over the whole periods between them.

Radial cuts only (the Sec. V pattern); scikit-fem and cholespy as in :mod:`cppr_fab.fea.solve`.
Units: mm, N, N·mm, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cppr_fab.fea.meshing import CellMesh, ray_hit, section_mesh, sweep, z_layers
from cppr_fab.model import torsion
from cppr_fab.model import transmission as tx
from cppr_fab.model.outline import inner_polygon, outer_polygon

__all__ = ["TorsionMesh", "TorsionResult", "closed_form_GJ", "transmission_mesh", "transmission_torsion"]

#: meshes: spoke spacing on the outer surface, largest and smallest layer (mm), triangles through the
#: wall. ``quick`` is the default test's; ``coarse`` and ``fine`` the study's (docs/loads.md)
MESHES = {"quick": {"circ_mm": 0.25, "dz_max": 0.4, "dz_min": 0.1, "n_wall": 2},
          "coarse": {"circ_mm": 0.12, "dz_max": 0.2, "dz_min": 0.05, "n_wall": 2},
          "fine": {"circ_mm": 0.06, "dz_max": 0.1, "dz_min": 0.025, "n_wall": 3}}


@dataclass(frozen=True)
class TorsionMesh:
    """The run's mesh and where to measure: the mid-gap planes ``z_a`` < ``z_b`` (mm) spanning
    ``periods`` whole periods of the pattern."""

    mesh: CellMesh
    z_a: float
    z_b: float
    cells_between: int


@dataclass(frozen=True)
class TorsionResult:
    """GJ_eff (N·mm²) of one tube's pattern: ``fea`` (this module), ``closed`` (the robot model's),
    ``saint_venant`` (the bridges' Saint-Venant twist alone with rigid rings, the model's lower
    bound) and ``uncut`` (G J of the stock tube); ``torque`` N·mm for the 1 rad end turn, ``dofs``."""

    fea: float
    closed: float
    saint_venant: float
    uncut: float
    torque: float
    dofs: int
    cells: int
    mesh: dict

    @property
    def ratio(self) -> float:
        """GJ_FEA / GJ_closed."""
        return self.fea / self.closed


def closed_form_GJ(tube, cut: str, g: float, h: float, gap: float, step: float) -> tuple[float, float]:
    """The robot model's GJ_eff of one tube's pattern (:func:`robot_statics.tube_pattern_GJ`) and the
    bridges' Saint-Venant-only part with rigid rings (a lower bound), N·mm²."""
    from cppr_fab.model import robot_statics as rs

    G = torsion.shear_modulus(tube.E)
    ring = gap / (G * torsion.closed_J(tube.section))
    full = rs.tube_pattern_GJ(tube, cut, g, h, gap, step)
    sv = (h + gap) / (h / (G * rs.cell_J(tube, cut, g)) + ring)
    return float(full), float(sv)


def transmission_mesh(tube, cut: str, g: float, h: float, gap: float, step: float, cells: int,
                      circ_mm: float, dz_max: float, dz_min: float, n_wall: int,
                      chord_mm: float | None = None) -> TorsionMesh:
    """``cells`` consecutive cells of one tube's pattern (module docstring), mm; the outlines at
    ``chord_mm`` (default min(0.005, t/30), the notch cells')."""
    if cut != "radial":
        raise ValueError("the transmission torsion cell is built for radial cuts (the Sec. V pattern) only")
    period = max(1, int(round(math.pi / step)))  # cells before the cut axes repeat (mod π)
    if cells < period + 2:
        raise ValueError(f"cells must be at least {period + 2} (a whole period between two end cells)")
    chord = min(0.005, tube.wall / 30) if chord_mm is None else chord_mm
    outer, bore = outer_polygon(tube.section, chord), inner_polygon(tube.section, chord)
    beta = float(tx.cut_half_angle(tube, cut, g))
    axes = sorted({round(math.fmod(j * step, math.pi), 12) for j in range(cells)})
    # g = 0: the stock tube (the verification case, G J exactly)
    edges = [a + s * beta + k * math.pi for a in axes for s in (-1, 1) for k in (0, 1)] if g > 0 else []
    spokes = [(ray_hit(bore, e), ray_hit(outer, e)) for e in edges]
    sec = section_mesh(outer, bore, spokes, lambda p: np.zeros(len(p), bool), circ_mm=circ_mm, n_wall=n_wall)
    cen = sec.points[sec.triangles].mean(axis=1)
    ang = np.arctan2(cen[:, 1], cen[:, 0])

    def cut_by(a: float) -> np.ndarray:
        d = np.abs(np.angle(np.exp(1j * (ang - a))))  # angle from the cut axis, [0, π]
        return ((d < beta) | (d > math.pi - beta)) & (g > 0)

    masks = {a: cut_by(a) for a in axes}
    z0 = [gap / 2 + j * (h + gap) for j in range(cells)]
    L = z0[-1] + h + gap / 2
    breaks = sorted({0.0, L, *z0, *(z + h for z in z0), *(z + h + gap / 2 for z in z0[:-1])})
    # layers graded toward the cut ends (none without cuts)
    graded = [g > 0 and any(abs(b - z) < 1e-12 or abs(b - z - h) < 1e-12 for z in z0) for b in breaks]
    zs = z_layers(breaks, dz_max, dz_min, graded=graded)
    none = np.zeros(len(sec.triangles), bool)

    def removed(zm: float) -> np.ndarray:
        for j, z in enumerate(z0):
            if z < zm < z + h:
                return masks[round(math.fmod(j * step, math.pi), 12)]
        return none

    mesh = sweep(sec, zs, (0.0, 0.0), removed=removed)
    # measure over whole periods between the mid-gap after cell 0 and the mid-gap before the last
    inner = ((cells - 2) // period) * period
    z_a = z0[0] + h + gap / 2
    return TorsionMesh(mesh=mesh, z_a=z_a, z_b=z_a + inner * (h + gap), cells_between=inner)


def _twist(tm: TorsionMesh, E: float, nu: float) -> tuple[float, float, int]:
    """(torque for a 1 rad end turn, twist between z_a and z_b, unknowns) of the clamped–turned run."""
    from cholespy import CholeskySolverD, MatrixType
    from skfem import Basis, ElementTetP2, MeshTet

    from cppr_fab.fea.solve import stiffness

    m = MeshTet(np.ascontiguousarray(tm.mesh.points), np.ascontiguousarray(tm.mesh.tets))
    basis = Basis(m, ElementTetP2(), intorder=2)
    K = stiffness(basis, E, nu)
    n = basis.N
    X = basis.doflocs
    L = float(tm.mesh.z_planes[-1])
    tol = 1e-9 * max(L, 1.0)
    bottom = np.nonzero(np.abs(X[2]) < tol)[0]
    top = np.nonzero(np.abs(X[2] - L) < tol)[0]
    D = np.concatenate([bottom, n + bottom, 2 * n + bottom, top, n + top, 2 * n + top])
    U = np.zeros(3 * n)
    U[top], U[n + top] = -X[1, top], X[0, top]
    free = np.setdiff1d(np.arange(3 * n), D)
    Kf = K[free]
    Kff = Kf[:, free].tocsr()
    Kff.sort_indices()
    chol = CholeskySolverD(Kff.shape[0], Kff.indptr.astype(np.int32), Kff.indices.astype(np.int32),
                           np.ascontiguousarray(Kff.data, dtype=np.float64), MatrixType.CSR)
    rhs = np.ascontiguousarray(-(Kf[:, D] @ U[D]))
    x = np.zeros_like(rhs)
    chol.solve(rhs, x)
    U[free] = x
    Rx, Ry = K[top] @ U, K[n + top] @ U
    T = float(X[0, top] @ Ry - X[1, top] @ Rx)

    def phi(z: float) -> float:
        on = np.nonzero(np.abs(X[2] - z) < tol)[0]
        if on.size == 0:
            raise RuntimeError(f"no mesh plane at z = {z:g} mm to measure the twist on")
        x, y = X[0, on], X[1, on]
        return float(np.sum(x * U[n + on] - y * U[on]) / np.sum(x * x + y * y))

    return T, phi(tm.z_b) - phi(tm.z_a), int(free.size)


def transmission_torsion(tube, cut: str, g: float, h: float, gap: float, step: float, cells: int = 4,
                         mesh: str | dict = "coarse", nu: float = torsion.NU) -> TorsionResult:
    """GJ_eff of one tube's transmission pattern by FEA and by the closed form (module docstring);
    ``mesh`` one of :data:`MESHES` or a dict of its four sizes."""
    opts = dict(mesh) if isinstance(mesh, dict) else MESHES[mesh]
    tm = transmission_mesh(tube, cut, g, h, gap, step, cells, **opts)
    T, dphi, dofs = _twist(tm, tube.E, nu)
    if not (math.isfinite(T) and dphi > 0):
        raise RuntimeError(f"the torsion solve gave torque {T!r} N·mm and twist {dphi!r} rad")
    closed, sv = closed_form_GJ(tube, cut, g, h, gap, step)
    return TorsionResult(fea=T * (tm.z_b - tm.z_a) / dphi, closed=closed, saint_venant=sv,
                         uncut=torsion.shear_modulus(tube.E, nu) * torsion.closed_J(tube.section), torque=T,
                         dofs=dofs, cells=cells, mesh=dict(opts))
