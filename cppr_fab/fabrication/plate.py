"""A print plate: both tubes lying in their print pose, side by side on the printer's bed.

Each tube lies as in its STL (:func:`~cppr_fab.fabrication.meshes.print_pose`: tube axis along
print x, resting on z = 0). The plate puts them next to each other across the bed (outer tube
first, ``GAP_MM`` apart) and places that block on the bed ``MARGIN_MM`` inside its edges:

* ``lengthwise`` — the block's long side along the bed's x, when it fits;
* ``crosswise`` — turned 90° about z (long side along the bed's y), when only that fits;
* ``diagonal`` — turned by the angle that leaves the most room to the edges, when a tube is
  longer than the bed's sides allow but fits across a diagonal;
* ``does not fit`` — none of these: the block is left lengthwise, centred, and the build-volume
  check (C605) fails.

Every pose is centred on the bed. The angle search is exact enough for a slicer: 0.05° steps,
then the room to the edges is recomputed at the chosen angle.

:func:`slicer_settings` is the printer the plate was laid out for, as PrusaSlicer settings that
``plate.3mf`` carries (``Metadata/Slic3r_PE.config``), so the slicer opens it on that bed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["GAP_MM", "MARGIN_MM", "PlateLayout", "longest_fit", "plate_layout", "place_on_plate", "plate_parts",
           "slicer_settings"]

#: Clear distance between the tubes across the bed, mm: room for the slicer's skirt and for
#: picking each part off the bed (PrusaSlicer's own arrange keeps 6 mm).
GAP_MM = 5.0
#: Clear distance from the block to the bed's edges, mm: PrusaSlicer's default skirt runs 6 mm
#: outside the parts (``skirt_distance``; measured 5.5 mm to its line centres), so 8 mm keeps the
#: skirt on the bed however tight the fit.
MARGIN_MM = 8.0
_STEP_DEG = 0.05


@dataclass(frozen=True)
class PlateLayout:
    """Where the tubes go: ``pose`` (lengthwise | crosswise | diagonal | does not fit), the turn
    about z in degrees, each part's offset of its own box corner before the turn (mm, in block
    coordinates), the block's size (mm), and ``room_mm``: the smallest clearance left to the bed's
    edges after the margin (negative when it does not fit), and the height against the bed's z."""

    pose: str
    angle_deg: float
    offsets: tuple[tuple[float, float], ...]
    block: tuple[float, float]
    bed: tuple[float, float, float]
    room_mm: float
    fits_height: bool

    @property
    def fits(self) -> bool:
        return self.pose != "does not fit"


def _room(a: float, b: float, X: float, Y: float, theta: float) -> float:
    """Smallest edge room of an a × b rectangle turned by theta (rad) and centred in X × Y."""
    c, s = abs(math.cos(theta)), abs(math.sin(theta))
    return min(X - (a * c + b * s), Y - (a * s + b * c)) / 2


def plate_layout(sizes, bed) -> PlateLayout:
    """The layout of parts with bounding boxes ``sizes`` [(length_x, width_y, height_z), …] (mm,
    each lying along x) on a bed ``bed`` = (x, y, z) mm (see the module docstring)."""
    sizes = [tuple(float(v) for v in s) for s in sizes]
    X, Y, Z = (float(v) for v in bed)
    if not all(math.isfinite(v) and v > 0 for s in sizes for v in s) or not all(
            math.isfinite(v) and v > 0 for v in (X, Y, Z)):
        raise ValueError(f"part sizes and bed must be positive and finite, got {sizes} and {bed}")
    a = max(s[0] for s in sizes)
    b = sum(s[1] for s in sizes) + GAP_MM * (len(sizes) - 1)
    offsets, y = [], 0.0
    for s in sizes:
        offsets.append((0.0, y))
        y += s[1] + GAP_MM
    Xm, Ym = X - 2 * MARGIN_MM, Y - 2 * MARGIN_MM
    fits_height = max(s[2] for s in sizes) <= Z
    candidates = [("lengthwise", 0.0), ("crosswise", 90.0)]
    for pose, deg in candidates:
        room = _room(a, b, Xm, Ym, math.radians(deg))
        if room >= 0:
            return PlateLayout(pose, deg, tuple(offsets), (a, b), (X, Y, Z), room, fits_height)
    degs = np.arange(_STEP_DEG, 90.0, _STEP_DEG)
    rooms = np.array([_room(a, b, Xm, Ym, math.radians(d)) for d in degs])
    k = int(np.argmax(rooms))
    if rooms[k] >= 0:
        deg = round(float(degs[k]), 2)
        return PlateLayout("diagonal", deg, tuple(offsets), (a, b), (X, Y, Z),
                           _room(a, b, Xm, Ym, math.radians(deg)), fits_height)
    return PlateLayout("does not fit", 0.0, tuple(offsets), (a, b), (X, Y, Z), _room(a, b, Xm, Ym, 0.0),
                       fits_height)


def longest_fit(layout: PlateLayout) -> float:
    """The longest part the layout's pose could hold with the same block width, mm (the limit the
    build-volume check reports; for a layout that does not fit, the lengthwise one)."""
    Xm, Ym = layout.bed[0] - 2 * MARGIN_MM, layout.bed[1] - 2 * MARGIN_MM
    b = layout.block[1]
    t = math.radians(layout.angle_deg)
    c, s = math.cos(t), math.sin(t)
    limits = []
    if c > 1e-12:
        limits.append((Xm - b * s) / c)
    if s > 1e-12:
        limits.append((Ym - b * c) / s)
    return min(limits)


def place_on_plate(vertices_list, layout: PlateLayout) -> list[np.ndarray]:
    """The parts' vertices (each (n, 3) mm, lying along x with its box corner at the origin, as
    print_pose gives them) moved to their places on the bed (bed corner at the origin)."""
    t = math.radians(layout.angle_deg)
    R = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
    a, b = layout.block
    X, Y, _ = layout.bed
    centre = np.array([X / 2, Y / 2])
    out = []
    for v, (ox, oy) in zip(vertices_list, layout.offsets):
        v = np.asarray(v, dtype=np.float64)
        xy = v[:, :2] + np.array([ox, oy]) - np.array([a / 2, b / 2])  # block centred on the origin
        placed = np.column_stack([xy @ R.T + centre, v[:, 2]])
        placed.flags.writeable = False
        out.append(placed)
    return out


def plate_parts(named_meshes, bed) -> tuple[PlateLayout, list[tuple[str, object]]]:
    """Lay out (name, mesh) pairs already in their print pose (anything with ``vertices`` and
    ``faces``, box corner at the origin) on ``bed`` (x, y, z) mm; returns the layout and the placed
    (name, :class:`trimesh.Trimesh`) pairs (same faces, unprocessed) for
    :func:`~cppr_fab.fabrication.threemf.threemf_bytes`."""
    import trimesh  # here, not at the top: check imports this module for the plate layout alone

    verts = [np.asarray(m.vertices, dtype=np.float64) for _, m in named_meshes]
    sizes = [tuple(v.max(axis=0) - v.min(axis=0)) for v in verts]
    layout = plate_layout(sizes, bed)
    placed = place_on_plate([v - v.min(axis=0) for v in verts], layout)
    return layout, [(name, trimesh.Trimesh(v, np.asarray(m.faces), process=False, validate=False))
                    for (name, m), v in zip(named_meshes, placed)]


def _num(x: float) -> str:
    """A setting's number as PrusaSlicer writes it: shortest form, no trailing zeros (mm)."""
    return format(float(x), ".10g")


def slicer_settings(bed, nozzle_mm: float | None = None) -> dict[str, str]:
    """PrusaSlicer settings for the printer ``bed`` = (x, y, z) mm (and its nozzle, mm): the
    rectangular bed with its corner at the origin, as the plate places the parts
    (``bed_shape = 0x0,Xx0,XxY,0xY``), the build height (``max_print_height``) and, when given,
    ``nozzle_diameter``; ``printer_technology = FFF``. Values as PrusaSlicer's config writes them."""
    X, Y, Z = (float(v) for v in bed)
    if not all(math.isfinite(v) and v > 0 for v in (X, Y, Z)):
        raise ValueError(f"bed must be three positive finite mm values, got {bed}")
    out = {"printer_technology": "FFF",
           "bed_shape": f"0x0,{_num(X)}x0,{_num(X)}x{_num(Y)},0x{_num(Y)}",
           "max_print_height": _num(Z)}
    if nozzle_mm is not None:
        if not (math.isfinite(nozzle_mm) and nozzle_mm > 0):
            raise ValueError(f"nozzle must be a positive finite mm value, got {nozzle_mm}")
        out["nozzle_diameter"] = _num(nozzle_mm)
    return out
