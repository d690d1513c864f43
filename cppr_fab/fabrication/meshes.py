"""Watertight tube meshes as :class:`trimesh.Trimesh`, in the design frame and lying as printed.

The mesh type passed from the geometry to the print files, the verification, the checks and the
report is trimesh's, built from manifold3d's output as it is: ``process=False``, so no vertex is
merged, no face dropped or reordered and nothing repaired (the triangles are exactly the boolean's;
see :mod:`cppr_fab.fabrication.solids`). Its measures (volume, bounds, watertightness, body count)
are trimesh's own.

Only ``build`` needs meshes: ``check``, ``simulate`` and ``design`` never import this module (their
geometry rules live in :mod:`cppr_fab.fabrication.feasibility` and
:mod:`cppr_fab.fabrication.placement`, which import no mesh library).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from cppr_fab.fabrication.feasibility import geometry_problems
from cppr_fab.fabrication.solids import tube_solid
from cppr_fab.model.errors import InfeasibleDesign
from cppr_fab.model.values import Design

__all__ = ["TubeMeshes", "build_meshes", "mesh_figures", "print_pose", "stl_bytes", "tube_mesh"]

# Rotation design → print: print_x = z, print_y = −y, print_z = x (det +1).
_PRINT_ROTATION = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])


@dataclass(frozen=True)
class TubeMeshes:
    """Both tube meshes in the design frame (mm)."""

    outer: trimesh.Trimesh
    inner: trimesh.Trimesh


def _trimesh(vertices: np.ndarray, faces: np.ndarray) -> trimesh.Trimesh:
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False, validate=False)


def tube_mesh(design: Design, which: str, z_range: tuple[float, float] | None = None) -> trimesh.Trimesh:
    """The ``which`` tube (or the part of it in ``z_range``, mm) as a float64 mesh, design frame.

    Does not check the design: call :func:`~cppr_fab.fabrication.feasibility.geometry_problems`
    first (as :func:`build_meshes` does).
    """
    m = tube_solid(design, which, z_range).to_mesh64()
    verts = np.asarray(m.vert_properties, dtype=np.float64)[:, :3]
    return _trimesh(np.ascontiguousarray(verts), np.asarray(m.tri_verts, dtype=np.int64))


def build_meshes(design: Design) -> TubeMeshes:
    """Both notched tubes as watertight meshes in the design frame.

    Raises :class:`InfeasibleDesign` listing :func:`geometry_problems` when there are any.
    """
    problems = geometry_problems(design)
    if problems:
        raise InfeasibleDesign(problems)
    return TubeMeshes(outer=tube_mesh(design, "outer"), inner=tube_mesh(design, "inner"))


def print_pose(mesh: trimesh.Trimesh, flip: bool = False) -> trimesh.Trimesh:
    """The tube lying as printed: print (x, y, z) = design (z, −y, x), bounding box min at 0.

    ``flip`` turns it over about the print x axis, (x, y, z) = design (z, y, −x), so backbones at
    +x rest on the bed instead (see :func:`~cppr_fab.fabrication.placement.backbones_down`). Both
    are proper rotations, so the faces keep their outward winding. A new mesh; ``mesh`` is unchanged.
    """
    R = _PRINT_ROTATION if not flip else np.diag([1.0, -1.0, -1.0]) @ _PRINT_ROTATION
    v = np.asarray(mesh.vertices, dtype=np.float64) @ R.T
    return _trimesh(v - v.min(axis=0), np.asarray(mesh.faces))


def stl_bytes(mesh: trimesh.Trimesh, header: str = "") -> bytes:
    """Binary STL of ``mesh`` (mm) by trimesh's exporter.

    trimesh writes an all-zero 80-byte header (no name, date or tool stamp), the triangle count,
    then per triangle its unit normal, three float32 corners and a zero attribute: the same design
    gives the same bytes. STL carries no unit; every slicer reads it as millimetres. ``header``:
    ASCII text put in the header (zero-padded; at most 80 characters, not starting with "solid",
    which would mark an ASCII STL).
    """
    data = trimesh.exchange.stl.export_stl(mesh)
    if not header:
        return data
    text = header.encode("ascii")
    if len(text) > 80 or text[:5].lower() == b"solid":
        raise ValueError(f"STL header must be at most 80 ASCII characters, not starting with 'solid': {header!r}")
    return text.ljust(80, b"\0") + data[80:]


def mesh_figures(mesh: trimesh.Trimesh) -> dict:
    """Report figures: triangle count, volume (mm³) and whether the mesh is watertight (trimesh's
    test: every edge shared by exactly two faces, wound consistently)."""
    return {
        "triangles": int(len(mesh.faces)),
        "volume_mm3": float(mesh.volume),
        "watertight": bool(mesh.is_watertight and mesh.is_winding_consistent),
    }
