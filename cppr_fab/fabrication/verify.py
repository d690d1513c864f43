"""Verify a tube mesh against the design it was built from: sound, one body, and the section model.

Every mesh the build writes passes through :func:`verify_tube` (the print-pose copies in the STLs
are checked to be that mesh turned and moved by :func:`verify_pose`). A mesh holds when it is

* watertight with consistent winding and exactly one body (trimesh's measures), of positive volume;
* sliced by the planes z = z_j + δ, z_j + h_j/2 and z_j + h_j − δ of every notch j
  (δ = min(chord_mm, h_j/4): the middle of the notch and just inside both of its ends, so a cutter
  moved along the axis by more than δ leaves a plane in the rigid tube), each slice's area and
  centroid agree with the exact section model (:func:`cppr_fab.model.sections.notch_section`):
  area A, centroid (s·γ̄, 0) in the design frame, with s = sign(cos φ) (the backbone toward s·x).

A robot segment's tubes also carry transmission cuts (:mod:`cppr_fab.model.transmission`: pairs of
equal cuts on opposite sides, turned from notch to notch). They are sliced the same way, three
planes per cut pair, and held to the pair's exact section: area A − 2 (A − A₁) (A₁ the section
with one such cut), centroid on the axis, and the second moments of the pair turned to its
angle a, ∫x² = I_across cos²a + I_along sin²a, ∫y² = I_across sin²a + I_along cos²a,
∫xy = (I_across − I_along) sin a cos a (:func:`cppr_fab.model.transmission.symmetric_moments`) —
the second moments are what the coupling model uses, and they see a pair turned to the wrong angle,
which area and centroid cannot.

Tessellation bound. The mesh's outlines are the polygons inscribed in the circles of radii r₁ (outer)
and r₂ = r₁ − wall (bore), n(r) sides each (:func:`cppr_fab.model.outline.circle_segments`, vertices
at ψ = 0, α, 2α, … with α = 2π/n), each within ``chord_mm`` of its circle (the sagitta), while the
region K a notch keeps (flat: x_own ≥ g − e; radial: |ψ| ≤ θ = π − g/(2 r₁)) is exact in both. So the
mesh's slice T and the exact section E differ only inside the circular segments between each circle
and its polygon, and only in those of the sides whose arcs meet K: the outer polygon loses them from
E, the bore polygon adds them. With k(r) such sides (2·⌈t/α⌉ for kept half-angle t = arccos((g − e)/r)
or θ) and segment area s(r) = r²(α − sin α)/2 ≤ r α · chord_mm,

    B_r = k(r) s(r) ≤ (kept perimeter of the circle) × chord_mm,
    |A_T − A_E| ≤ max(B_r₁, B_r₂)          (the two differences have opposite signs),
    |c_T − c_E| = |∫ (p − c_E) d(μ_T − μ_E)| / A_T ≤ (R_r₁ B_r₁ + R_r₂ B_r₂) / A_T,

with R_r the largest distance from c_E = (γ̄, 0) (own frame) to a point of those segments. The bound
is 0 for square and hexagon tubes, whose outlines are exact; their transmission pairs are held to
the pair section clipped at each pair's own angle
(:func:`cppr_fab.model.transmission_polygons.pair_section`, the outline fixed and the cut strip
turned, as the cutters are), so only the rounding allowance remains. Float64 rounding in the booleans and the
sums adds :data:`ROUNDING` relative to A and to r₁ (the booleans work to ~1e-12 of the part's size;
the builder's tests hold slices to the tessellated polygons at 1e-9).

For a transmission pair the kept region at radius r is two arcs of width w = π − 2β (radial) or
π − 2 arccos(min(1, (r₁ − g)/r)) (flat), each meeting at most ⌈w/α⌉ + 1 sides whatever the pair's
angle: B_r = min(n, 2 (⌈w/α⌉ + 1)) s(r), and since every point of a band lies within r of the axis,
|Δ∫x²|, |Δ∫y²| ≤ Σ r² B_r, |Δ∫xy| ≤ Σ r² B_r / 2 and the first moment's |Δ| ≤ Σ r B_r.

The slices are taken with trimesh (:func:`trimesh.intersections.mesh_plane`) on the triangles that
straddle each plane only, all planes in one call, so the cost stays linear in the notch count. The
segments are oriented by their faces' outward normals (the slice lies to their left) and integrated
by Green's theorem; trimesh's own ``Path2D`` area needs shapely, which the project does not depend on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh
from trimesh.intersections import mesh_plane

from cppr_fab.fabrication.placement import notch_cuts, tube_span
from cppr_fab.model.outline import circle_segments
from cppr_fab.model.sections import notch_section, uncut_section
from cppr_fab.model.transmission import pair_area, symmetric_moments
from cppr_fab.model.transmission_polygons import pair_section
from cppr_fab.model.values import Design, TubeSection

__all__ = ["ROUNDING", "Verification", "notch_planes", "slice_moments", "slice_second_moments", "slice_segments",
           "tessellation_bound", "transmission_planes", "verify_pose", "verify_tube"]

#: Relative float64 allowance added to the tessellation bound (of the area, and of r₁ for centroids).
ROUNDING = 1e-9


@dataclass(frozen=True)
class Verification:
    """What :func:`verify_tube` found for one tube (mm, mm², mm³; notches 1-based).

    ``area_deviation`` is the worst |A_mesh − A| / A over all planes, ``area_bound`` the relative
    bound at that plane, ``area_notch`` / ``area_z_mm`` where it occurs (worst = largest share of its
    bound); likewise the centroid distance |c_mesh − c| in mm. ``problems`` says what fails.
    """

    watertight: bool
    bodies: int
    volume_mm3: float
    planes: int
    area_deviation: float
    area_bound: float
    area_notch: int
    area_z_mm: float
    centroid_deviation_mm: float
    centroid_bound_mm: float
    centroid_notch: int
    centroid_z_mm: float
    problems: tuple[str, ...] = ()
    #: the transmission cuts' slices (None when the tube has none): planes, and the worst quantity
    #: (largest share of its bound) with its deviation, bound, cut (1-based) and plane
    transmission: dict | None = None

    @property
    def holds(self) -> bool:
        return not self.problems

    def to_dict(self) -> dict:
        """The ``tubes.<tube>.verified`` object of report.json."""
        return {
            "holds": self.holds,
            "watertight": self.watertight,
            "bodies": self.bodies,
            "volume_mm3": self.volume_mm3,
            "planes": self.planes,
            "area": {"worst_relative_deviation": self.area_deviation, "bound": self.area_bound,
                     "notch": self.area_notch, "z_mm": self.area_z_mm},
            "centroid": {"worst_deviation_mm": _finite(self.centroid_deviation_mm),
                         "bound_mm": _finite(self.centroid_bound_mm),
                         "notch": self.centroid_notch, "z_mm": self.centroid_z_mm},
            "problems": list(self.problems),
            **({} if self.transmission is None else {"transmission": self.transmission}),
        }


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def notch_planes(design: Design, which: str) -> tuple[np.ndarray, np.ndarray]:
    """Slice heights z (mm) and their 0-based notch: z_j + δ, z_j + h_j/2, z_j + h_j − δ per notch."""
    z, h, _, _ = notch_cuts(design, which)
    d = np.minimum(design.chord_mm, h / 4)
    planes = np.column_stack([z + d, z + h / 2, z + h - d])
    return planes.ravel(), np.repeat(np.arange(len(z)), 3)


def tessellation_bound(section: TubeSection, cut: str, g, gamma, chord_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """(area bound mm², first-moment bound mm³) per notch between the mesh's slice and the exact
    section; divide the second by the slice's area for the centroid bound. See the module docstring.

    g and γ̄ (mm) are arrays over the notches. Zero for squares and hexagons.
    """
    g, gamma = np.asarray(g, dtype=np.float64), np.asarray(gamma, dtype=np.float64)
    if section.shape != "circle":
        return np.zeros_like(g), np.zeros_like(g)
    r1 = section.od / 2
    areas, moments = [], np.zeros_like(g)
    for r in (r1, r1 - section.wall):
        n = circle_segments(r, chord_mm)
        alpha = 2 * math.pi / n
        if cut == "flat":
            t = np.arccos(np.clip((g - section.half_extent) / r, -1.0, 1.0))
        else:
            t = np.full_like(g, math.pi - g / (2 * r1))
        sides = np.minimum(n, 2 * np.ceil(t / alpha))
        band = sides * r * r * (alpha - math.sin(alpha)) / 2
        # farthest segment point from c_E: |ρ e^{iψ} − c|² is convex in ρ ∈ [r cos(α/2), r] and
        # linear in cos ψ ∈ [cos(sides·α/2), 1], so its largest value is at a corner of that box
        cos_t = np.cos(np.minimum(math.pi, sides * alpha / 2))
        far2 = np.zeros_like(g)
        for rho in (r * math.cos(alpha / 2), r):
            for c in (cos_t, 1.0):
                far2 = np.maximum(far2, rho * rho + gamma * gamma - 2 * rho * gamma * c)
        areas.append(band)
        moments = moments + np.sqrt(far2) * band
    return np.maximum(*areas), moments


def slice_segments(mesh: trimesh.Trimesh, zs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The mesh's sections by the planes z = zs[k] as oriented segments p → q (mm, (s, 2) each) and
    the index k of each segment's plane; the section lies to the left of every segment.

    Each triangle straddling a plane is copied once per plane it straddles, moved down by that
    plane's height, and the copies are cut by z = 0 in one trimesh call; each segment is then
    turned so that its face's outward normal is on its right.
    """
    zs = np.asarray(zs, dtype=np.float64)
    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    fz = v[:, 2][f]
    order = np.argsort(zs, kind="stable")
    first = np.searchsorted(zs[order], fz.min(axis=1), "left")
    count = np.searchsorted(zs[order], fz.max(axis=1), "right") - first
    face = np.repeat(np.arange(len(f)), count)
    step = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    plane = order[np.repeat(first, count) + step]
    tri = v[f[face]]
    tri[:, :, 2] -= zs[plane][:, None]
    copies = trimesh.Trimesh(tri.reshape(-1, 3), np.arange(3 * len(face)).reshape(-1, 3),
                             process=False, validate=False)
    segs, hit = mesh_plane(copies, plane_normal=[0.0, 0.0, 1.0], plane_origin=[0.0, 0.0, 0.0],
                           return_faces=True)
    p, q = segs[:, 0, :2].copy(), segs[:, 1, :2].copy()
    n = copies.face_normals[hit][:, :2]
    d = q - p
    flip = d[:, 1] * n[:, 0] - d[:, 0] * n[:, 1] < 0
    p[flip], q[flip] = q[flip], p[flip].copy()
    return p, q, plane[hit]


def slice_second_moments(mesh: trimesh.Trimesh, zs) -> tuple[np.ndarray, ...]:
    """Area (mm²), first moments ∫x, ∫y (mm³) and second moments ∫x², ∫y², ∫xy (mm⁴) about the
    plane's origin of the mesh's section by each plane z = zs[k] (Green's theorem)."""
    p, q, k = slice_segments(mesh, zs)
    m = len(np.atleast_1d(zs))
    (xp, yp), (xq, yq) = p.T, q.T
    c = xp * yq - xq * yp
    sums = (c / 2, (xp + xq) * c / 6, (yp + yq) * c / 6, (xp * xp + xp * xq + xq * xq) * c / 12,
            (yp * yp + yp * yq + yq * yq) * c / 12, (xp * yq + 2 * xp * yp + 2 * xq * yq + xq * yp) * c / 24)
    return tuple(np.bincount(k, w, m) for w in sums)


def transmission_planes(design: Design, which: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Slice heights z (mm), their 0-based transmission cut and its angle a (rad): three planes per
    cut pair lying wholly in the tube and clear of every notch (as :func:`notch_planes`)."""
    pat = design.extras.get("transmission")
    if pat is None or (pat.g_outer if which == "outer" else pat.g_inner) == 0:  # g = 0: this tube is uncut
        return np.zeros(0), np.zeros(0, dtype=int), np.zeros(0)
    z0, z1 = tube_span(design, which)
    zb, hn, _, _ = notch_cuts(design, which)
    z, a = np.asarray(pat.z_bases(), dtype=np.float64), np.asarray(pat.angles(), dtype=np.float64)
    clear = ~((z[:, None] < zb[None, :] + hn[None, :]) & (z[:, None] + pat.h > zb[None, :])).any(axis=1)
    keep = np.flatnonzero((z >= z0) & (z + pat.h <= z1) & clear)
    d = min(design.chord_mm, pat.h / 4)
    planes = np.column_stack([z[keep] + d, z[keep] + pat.h / 2, z[keep] + pat.h - d])
    return planes.ravel(), np.repeat(keep, 3), np.repeat(a[keep], 3)


def _pair_bands(section: TubeSection, cut: str, g: float, chord_mm: float) -> list[tuple[float, float]]:
    """(r, B_r) for the outer circle and the bore: the band area where a transmission pair's mesh
    slice may differ from its exact section (module docstring)."""
    r1 = section.od / 2
    out = []
    for r in (r1, r1 - section.wall):
        n = circle_segments(r, chord_mm)
        alpha = 2 * math.pi / n
        if cut == "radial":
            w = math.pi - g / r1
        else:
            w = math.pi - 2 * math.acos(min(1.0, (r1 - g) / r))
        sides = min(n, 2 * (math.ceil(w / alpha) + 1))
        out.append((r, sides * r * r * (alpha - math.sin(alpha)) / 2))
    return out


def _polygon_exact(sec: TubeSection, g: float, a: np.ndarray) -> dict:
    """Square/hexagon pairs: area, first and second moments (design frame) of each plane's pair
    section, clipped at its own angle (:func:`cppr_fab.model.transmission_polygons.pair_section`)."""
    angles, which = np.unique(np.mod(a, 2 * np.pi), return_inverse=True)
    rows = []
    for ang in angles:
        ps = pair_section(sec, g, float(ang))
        J = ps.design_frame()
        rows.append((ps.area, 0.0, 0.0, J[0, 0], J[1, 1], J[0, 1]))
    table = np.asarray(rows, dtype=np.float64)[np.asarray(which).ravel()]
    return dict(zip(("area", "x", "y", "xx", "yy", "xy"), table.T))


def _verify_transmission(design: Design, which: str, mesh: trimesh.Trimesh) -> tuple[dict | None, list[str]]:
    """The transmission cuts' slices against the pair's exact section (module docstring)."""
    zs, cut_index, a = transmission_planes(design, which)
    if not len(zs):
        return None, []
    pat = design.extras["transmission"]
    tube = design.outer if which == "outer" else design.inner
    sec, g = tube.section, pat.g_outer if which == "outer" else pat.g_inner
    full = uncut_section(sec)
    if sec.shape == "circle":
        area_e = pair_area(tube, pat.cut, g)
        i_across, i_along = (float(v) for v in symmetric_moments(tube, pat.cut, g))
        c, s = np.cos(a), np.sin(a)
        exact = {"area": np.full(len(zs), area_e), "x": np.zeros(len(zs)), "y": np.zeros(len(zs)),
                 "xx": i_across * c * c + i_along * s * s, "yy": i_across * s * s + i_along * c * c,
                 "xy": (i_across - i_along) * s * c}
        bands = _pair_bands(sec, pat.cut, g, design.chord_mm)
    else:  # exact outlines: each angle's clipped polygon section, bound only float rounding
        exact, bands = _polygon_exact(sec, g, a), [(0.0, 0.0)]
        area_e = float(exact["area"].max())
    got = dict(zip(("area", "x", "y", "xx", "yy", "xy"), slice_second_moments(mesh, zs)))
    b1 = sum(r * b for r, b in bands)
    b2 = sum(r * r * b for r, b in bands)
    i_full = float(full.I)
    bound = {"area": max(b for _, b in bands) + ROUNDING * area_e,
             "x": b1 + ROUNDING * area_e * sec.od / 2, "y": b1 + ROUNDING * area_e * sec.od / 2,
             "xx": b2 + ROUNDING * i_full, "yy": b2 + ROUNDING * i_full, "xy": b2 / 2 + ROUNDING * i_full}
    names = {"area": "area (mm²)", "x": "first moment ∫x dA (mm³)", "y": "first moment ∫y dA (mm³)",
             "xx": "second moment ∫x² dA (mm⁴)", "yy": "second moment ∫y² dA (mm⁴)", "xy": "product ∫xy dA (mm⁴)"}
    worst, problems = None, []
    for key in exact:
        dev = np.abs(got[key] - exact[key])
        share = dev / bound[key]
        k = int(np.argmax(np.where(np.isfinite(share), share, np.inf)))
        if worst is None or not share[k] <= worst["share"]:
            worst = {"share": float(share[k]), "quantity": names[key], "deviation": float(dev[k]),
                     "bound": float(bound[key]), "cut": int(cut_index[k]) + 1, "z_mm": float(zs[k])}
        if not dev[k] <= bound[key]:
            problems.append(f"transmission cut {cut_index[k] + 1} (angle {math.degrees(a[k]):.4g}°): the slice at "
                            f"z = {zs[k]:.6g} mm has {names[key]} {got[key][k]:.6g}, the pair's section "
                            f"{exact[key][k]:.6g} (off by {dev[k]:.3g}, bound {bound[key]:.3g})")
    assert worst is not None
    worst.pop("share")
    return {"planes": int(len(zs)), "worst": worst}, problems


def slice_moments(mesh: trimesh.Trimesh, zs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Area (mm²) and centroid x, y (mm) of the mesh's section by each plane z = zs[k] (Green's
    theorem over :func:`slice_segments`). A plane that meets no triangle has area 0, centroid nan."""
    p, q, k = slice_segments(mesh, zs)
    m = len(np.atleast_1d(zs))
    c = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
    area = np.bincount(k, c, m) / 2
    with np.errstate(invalid="ignore", divide="ignore"):
        cx = np.bincount(k, (p[:, 0] + q[:, 0]) * c, m) / (6 * area)
        cy = np.bincount(k, (p[:, 1] + q[:, 1]) * c, m) / (6 * area)
    return area, cx, cy


def verify_tube(design: Design, which: str, mesh: trimesh.Trimesh) -> Verification:
    """Check ``mesh`` (design frame) against ``which`` tube of ``design``; see the module docstring."""
    sec = (design.outer if which == "outer" else design.inner).section
    watertight = bool(mesh.is_watertight and mesh.is_winding_consistent)
    bodies = int(mesh.body_count)
    volume = float(mesh.volume)
    problems = []
    if not watertight:
        problems.append("not watertight (an edge not shared by exactly two consistently wound faces)")
    if bodies != 1:
        problems.append(f"{bodies} bodies, not one")
    if not (math.isfinite(volume) and volume > 0):
        problems.append(f"volume {volume:.6g} mm³ is not positive")

    zs, j = notch_planes(design, which)
    _, _, g, s = notch_cuts(design, which)
    exact = notch_section(sec, design.cut, g)
    area_e, gamma = np.asarray(exact.area)[j], np.asarray(exact.gamma)[j]
    area, cx, cy = slice_moments(mesh, zs)
    band, moment = (b[j] for b in tessellation_bound(sec, design.cut, g, np.asarray(exact.gamma), design.chord_mm))
    area_dev = np.abs(area - area_e) / area_e
    area_bound = band / area_e + ROUNDING
    with np.errstate(invalid="ignore", divide="ignore"):
        cen_dev = np.hypot(cx - s[j] * gamma, cy)
        cen_bound = np.where(area > 0, moment / area, np.inf) + ROUNDING * sec.od / 2
    cen_dev = np.where(np.isfinite(cen_dev), cen_dev, np.inf)
    ka = int(np.argmax(area_dev / area_bound))
    kc = int(np.argmax(cen_dev / cen_bound))
    if not area_dev[ka] <= area_bound[ka]:
        problems.append(f"notch {j[ka] + 1}: the slice at z = {zs[ka]:.6g} mm has area {area[ka]:.6g} mm², the "
                        f"section model {area_e[ka]:.6g} mm² (off by {area_dev[ka]:.3g}, bound {area_bound[ka]:.3g})")
    if not cen_dev[kc] <= cen_bound[kc]:
        problems.append(f"notch {j[kc] + 1}: the slice at z = {zs[kc]:.6g} mm has its centroid {cen_dev[kc]:.3g} mm "
                        f"from the section model's (s·γ̄ = {s[j[kc]] * gamma[kc]:.6g} mm; bound {cen_bound[kc]:.3g} mm)")
    transmission, more = _verify_transmission(design, which, mesh)
    problems += more
    return Verification(
        watertight=watertight, bodies=bodies, volume_mm3=volume, planes=len(zs), transmission=transmission,
        area_deviation=float(area_dev[ka]), area_bound=float(area_bound[ka]), area_notch=int(j[ka]) + 1,
        area_z_mm=float(zs[ka]), centroid_deviation_mm=float(cen_dev[kc]), centroid_bound_mm=float(cen_bound[kc]),
        centroid_notch=int(j[kc]) + 1, centroid_z_mm=float(zs[kc]), problems=tuple(problems),
    )


def verify_pose(design_mesh: trimesh.Trimesh, posed: trimesh.Trimesh, verified: Verification) -> Verification:
    """``verified`` extended to the print-pose copy: the same faces, its vertices a proper rigid
    motion of the verified mesh's (to :data:`ROUNDING` of the part's size).

    A rigid motion keeps watertightness, bodies, volume and sections, so such a copy holds exactly
    when the verified mesh does. The motion is fitted by least squares (Kabsch: the SVD of the 3 × 3
    covariance of the centred vertices, restricted to rotations); anything else is a problem.
    """
    problems = list(verified.problems)
    if not np.array_equal(np.asarray(posed.faces), np.asarray(design_mesh.faces)):
        problems.append("the print-pose mesh does not have the verified mesh's faces")
    else:
        a, b = np.asarray(design_mesh.vertices), np.asarray(posed.vertices)
        a, b = a - a.mean(axis=0), b - b.mean(axis=0)
        u, _, vt = np.linalg.svd(a.T @ b)
        d = np.sign(np.linalg.det(vt.T @ u.T))
        rotation = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
        off = float(np.abs(a @ rotation.T - b).max())
        size = float(np.ptp(a, axis=0).max())
        if not off <= ROUNDING * size:
            problems.append(f"the print-pose mesh is not the verified one turned and moved (off by {off:.3g} mm "
                            f"after the best rotation)")
    return Verification(**{**verified.__dict__, "problems": tuple(problems)})
