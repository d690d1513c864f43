"""Each tube's laser cuts against the same tube's mesh, read back the way a lab reads them (C611).

For every template (the print templates made laser designs, so squares, hexagons and flat cuts on
circles are covered) and both segments of the two-segment robot, each tube's files are read by
readers written here, independent of cppr-fab's own read-back (:mod:`cppr_fab.fabrication.laser_verify`):

* the STL with trimesh, taken back from its print pose (axis at the proximal end cap's box centre,
  the pose's turn-over from the build) and sliced with ``trimesh.intersections.mesh_multiplane``
  between its distinct heights; the outer surface's angular cover per slice is a union of
  intervals, and the openings are its gaps, merged over consecutive slices;
* the DXF with ezdxf's document API and ``ezdxf.bbox``; seam-split pieces joined;
* the G-code with pygcode, motion and beam state tracked per block.

Each file's cuts are matched one to one with the STL's openings; X, length, Y (the centre) and the
removed arc must agree within the bound stated in ``_bounds``.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math

import ezdxf
import numpy as np
import pytest
import trimesh
from ezdxf import bbox
from pygcode import Line
from trimesh.intersections import mesh_multiplane

from cppr_fab.app.build import _laser_files
from cppr_fab.app.design_file import parse_design
from cppr_fab.app.robot_build import build_robot, with_transmission
from cppr_fab.app.robot_file import parse_robot
from cppr_fab.fabrication import meshes as geometry
from cppr_fab.fabrication import placement
from cppr_fab.fabrication.laser import job as laser_job_module
from cppr_fab.fabrication.laser import laser_job
from cppr_fab.fabrication.laser.dxf import job_dxf_bytes
from cppr_fab.fabrication.laser.gcode import job_gcode_text
from cppr_fab.fabrication.laser_verify import verify_laser_files
from cppr_fab.model.design import resolve
from cppr_fab.model.robot import resolve_robot

from helpers import ROBOT_TEMPLATES, TEMPLATES, template

ROBOT = "sec5_two_segment_nitinol"
SINGLE = [p.stem for p in TEMPLATES]
CASES = SINGLE + [f"{ROBOT}:seg{k}" for k in (1, 2)]
assert len(ROBOT_TEMPLATES) == 1 and ROBOT_TEMPLATES[0].stem == ROBOT  # a new robot template gets its cases here


def _laser_design(name: str):
    """The resolved design of a case: a template (a print template with ``method: laser``) or a
    robot segment with its transmission."""
    if ":" in name:
        k = int(name.rsplit(":seg", 1)[1])
        return with_transmission(resolve_robot(parse_robot(template(ROBOT)))).segments[k - 1].design
    data = template(name)
    data["fabrication"]["method"] = "laser"
    return resolve(parse_design(data)).design


@pytest.fixture(scope="module")
def cases():
    """name → (design, {tube: (stl bytes, flip)}, laser files, meshes), made as the build makes them."""
    out = {}
    for name in CASES:
        d = _laser_design(name)
        meshes = geometry.build_meshes(d)
        stls = {}
        for t in ("outer", "inner"):
            flip = placement.backbones_down(d, t)
            stls[t] = (geometry.stl_bytes(geometry.print_pose(getattr(meshes, t), flip=flip)), flip)
        files, _ = _laser_files(d, meshes, r12=True)
        out[name] = (d, stls, files, meshes)
    return out


# --------------------------------------------------------------------------- independent readers


@dataclasses.dataclass(frozen=True)
class Cut:
    x0: float
    x1: float
    y: float  # centre, mm from the seam, in [0, P)
    arc: float


def _circ(d, P):
    """Distance on a circle of circumference P."""
    return np.abs((np.asarray(d) + P / 2) % P - P / 2)


class Unwrap:
    """The laser's Y of a design-frame angle on the tube's exact outline: r₁ψ on a circle; on a
    polygon, the length along its sides (the STL's end-cap corners) from the point at ψ = 0."""

    def __init__(self, d, tube, corners):
        sec = (d.outer if tube == "outer" else d.inner).section
        self.circle = sec.shape == "circle"
        self.r1 = sec.od / 2
        if self.circle:
            self.P = math.pi * sec.od
        else:
            c = corners[np.argsort(np.arctan2(corners[:, 1], corners[:, 0]))]
            self.corners = c
            self.P = float(np.sum(np.hypot(*(np.roll(c, -1, axis=0) - c).T)))
        self.seam = self._pos(math.radians(d.fabrication.laser.get("seam_angle_deg", 0.0)))

    def _pos(self, psi):
        if self.circle:
            return (self.r1 * psi) % self.P
        c, acc = self.corners, 0.0
        u = np.array([math.cos(psi), math.sin(psi)])
        for i in range(len(c)):
            a, b = c[i], c[(i + 1) % len(c)]
            e = b - a
            den = u[0] * e[1] - u[1] * e[0]
            t = (a[0] * u[1] - a[1] * u[0]) / den if den else -1
            lam = (a[0] * e[1] - a[1] * e[0]) / den if den else -1
            if -1e-9 <= t <= 1 + 1e-9 and lam > 0:
                return acc + t * float(np.hypot(*e))
            acc += float(np.hypot(*e))
        raise AssertionError("ray misses the outline")

    def y(self, psi):
        return (self._pos(psi) - self.seam) % self.P


def stl_openings(d, tube, stl: bytes, flip: bool):
    """Openings of the outer surface of an STL in its print pose, in the tube's laser frame."""
    m = trimesh.load(io.BytesIO(stl), file_type="stl")
    v = np.asarray(m.vertices, dtype=float)
    size = float(np.abs(v).max())
    eps = 2.0 ** -24 * size * 4  # float32 STL: a few units in the last place of the largest coordinate
    cap = v[np.abs(v[:, 0]) <= eps]  # the proximal end (print x = X; the box starts at 0)
    cy, cz = 0.5 * (cap[:, 1].min() + cap[:, 1].max()), 0.5 * (cap[:, 2].min() + cap[:, 2].max())
    # print (x, y, z) = design (z, -y, x); turned over: design (z, y, -x)
    xd, yd = (-(v[:, 2] - cz), v[:, 1] - cy) if flip else (v[:, 2] - cz, -(v[:, 1] - cy))
    design = trimesh.Trimesh(np.column_stack([xd, yd, v[:, 0]]), m.faces, process=False)
    rc = np.hypot(xd, yd)[np.abs(v[:, 0]) <= eps]
    capd = np.column_stack([xd, yd])[np.abs(v[:, 0]) <= eps]
    r_max = rc.max()
    corners = capd[rc >= r_max - eps]
    apothem = r_max * math.cos(math.pi / len(corners))  # regular outline: n corners on the circle
    un = Unwrap(d, tube, corners)
    xs = np.unique(v[:, 0])
    xs = xs[np.concatenate([[True], np.diff(xs) > eps])]
    mids = 0.5 * (xs[:-1] + xs[1:])
    lines, to3d, _ = mesh_multiplane(design, [0, 0, 0], [0, 0, 1], mids)
    gaps = []  # per slice: [(start angle, end angle)]
    for seg2, T in zip(lines, to3d):
        seg2 = np.asarray(seg2).reshape(-1, 2, 2)
        pts = np.concatenate([seg2, np.zeros(seg2.shape[:2] + (1,)), np.ones(seg2.shape[:2] + (1,))], axis=2)
        p3 = pts @ np.asarray(T).T
        a, b = p3[:, 0, :2], p3[:, 1, :2]
        mid = 0.5 * (a + b)
        on = (np.hypot(*a.T) >= apothem - eps) & (np.hypot(*b.T) >= apothem - eps) & (np.hypot(*mid.T) >= apothem - eps)
        ta, tb = np.arctan2(a[on, 1], a[on, 0]), np.arctan2(b[on, 1], b[on, 0])
        span = np.mod(tb - ta, 2 * math.pi)
        start = np.where(span <= math.pi, ta, tb) % (2 * math.pi)
        width = np.minimum(span, 2 * math.pi - span)
        order = np.argsort(start)
        start, end = start[order], start[order] + width[order]
        g, reach = [], end[0] if len(end) else 0.0
        for s0, e0 in zip(start[1:], end[1:]):
            if s0 > reach + 1e-6:
                g.append((reach, s0))
            reach = max(reach, e0)
        if len(start) and start[0] + 2 * math.pi > reach + 1e-6:
            g.append((reach, start[0] + 2 * math.pi))
        gaps.append(g)
    openings, run = [], {}
    for i, g in enumerate(gaps):
        nxt = {}
        for s0, e0 in g:
            key = min(run, key=lambda k: abs(k[0] - s0) + abs(k[1] - e0), default=None)
            if key is not None and abs(key[0] - s0) + abs(key[1] - e0) < 1e-6:
                nxt[(s0, e0)] = run.pop(key)
            else:
                nxt[(s0, e0)] = i
        for (s0, e0), first in run.items():
            openings.append((first, i - 1, s0, e0))
        run = nxt
    openings += [(first, len(gaps) - 1, s0, e0) for (s0, e0), first in run.items()]
    out = []
    for first, last, s0, e0 in openings:
        ys, ye = un.y(s0), un.y(e0)
        arc = (ye - ys) % un.P
        out.append(Cut(float(xs[first]), float(xs[last + 1]), (ys + arc / 2) % un.P, arc))
    return sorted(out, key=lambda c: (c.x0, c.y)), un.P, eps


def dxf_cuts(data: bytes, P: float, grow: float):
    """CUT entities' extents (ezdxf.bbox), seam pieces joined, grown by the electropolish allowance."""
    doc = ezdxf.read(io.StringIO(data.decode("utf-8")))
    boxes = []
    for e in doc.modelspace().query('*[layer=="CUT"]'):
        ext = bbox.extents([e])
        boxes.append((ext.extmin.x, ext.extmax.x, ext.extmin.y, ext.extmax.y))
    groups = {}
    for b in boxes:
        groups.setdefault((round(b[0], 6), round(b[1], 6)), []).append(b)
    out = []
    for pieces in groups.values():
        pieces = sorted(pieces, key=lambda b: b[2])
        while pieces:
            b = pieces.pop(0)
            y0, y1 = b[2], b[3]
            if abs(y0) < 1e-9:  # starts on the seam: its other piece ends at Y = P
                top = [c for c in pieces if abs(c[3] - P) < 1e-9]
                if top:
                    pieces.remove(top[0])
                    y0, y1 = top[0][2] - P, b[3]
            out.append(Cut(b[0] - grow, b[1] + grow, ((y0 + y1) / 2) % P, y1 - y0 + 2 * grow))
    return sorted(out, key=lambda c: (c.x0, c.y))


def gcode_cuts(text: str, P: float, job, grow: float):
    """Burns' beam-centre boxes read with pygcode (marks, with no extent in Y, left out), grown by
    electropolish + half a kerf."""
    s = job.settings
    word = s.rotary_axis
    scale = P / 360 if word == "A" else 1.0
    pos, motion, on, burns = {"X": None, word: None}, None, False, []
    for raw in text.splitlines():
        line = Line(raw)
        for g in line.block.gcodes:
            name = type(g).__name__
            if name in ("GCodeRapidMove", "GCodeLinearMove"):
                motion = name
                new = {k: float(v.value) for k, v in g.params.items()}
                if on and name == "GCodeLinearMove":
                    if not burns[-1]:
                        burns[-1].append((pos["X"], pos[word] * scale))
                    pos.update(new)
                    burns[-1].append((pos["X"], pos[word] * scale))
                pos.update(new)
        for w in line.block.words:
            if w.letter == "M":
                code = f"M{int(w.value)}"
                if code == s.laser_off_code:
                    on = False
                elif code in (s.laser_on_code, "M3") and not on:
                    on = True
                    burns.append([])
    out = []
    for b in burns:
        a = np.asarray(b)
        if len(a) and np.ptp(a[:, 1]) > 1e-9:
            (x0, y0), (x1, y1) = a.min(axis=0), a.max(axis=0)
            out.append(Cut(x0 - grow, x1 + grow, ((y0 + y1) / 2) % P, y1 - y0 + 2 * grow))
    return sorted(out, key=lambda c: (c.x0, c.y))


def _bounds(d, tube, cut: Cut, eps: float, kind: str, P: float):
    """(X bound, Y-centre bound, arc bound), mm.

    STL: float32 coordinates, ``eps`` (a few ulps of the largest coordinate) on each of X and the
    transverse coordinates; an angle then moves by ≤ 2 eps / apothem, taken as 4 eps of surface at
    each end. G-code: half a unit of the 4th decimal on each edge (X; A as P/360 mm per degree). A
    flat cut on a circle meets the inscribed polygon (apothem a = r₁ cos(π/n), n of the design's
    chord): each end of the opening within r₁(θ − arccos(r₁ cos θ / a)) of the exact circle's.
    """
    sec = (d.outer if tube == "outer" else d.inner).section
    x, y = 2 * eps, 4 * eps
    if kind == "nc":
        x += 5e-5
        y += 5e-5 * (P / 360 if laser_job(d, tube).settings.rotary_axis == "A" else 1.0)
    flat = 0.0
    if sec.shape == "circle" and d.cut == "flat":
        r1 = sec.od / 2
        n = max(8, 4 * math.ceil(math.ceil(math.pi / math.acos(1 - d.chord_mm / r1)) / 4))
        a = r1 * math.cos(math.pi / n)
        th = min(cut.arc / (2 * r1), math.pi)
        flat = r1 * abs(th - math.acos(float(np.clip(r1 * math.cos(th) / a, -1.0, 1.0))))
    return x, y + flat, 2 * (y + flat)


def _compare(d, tube, cuts, openings, P, eps, kind):
    """Pair cuts with openings one to one (the opening holding the cut's centre) and hold them to
    the bounds; returns the problems."""
    left = list(openings)
    problems = []
    for c in cuts:
        xm = 0.5 * (c.x0 + c.x1)
        hold = [o for o in left if o.x0 <= xm <= o.x1 and _circ(o.y - c.y, P) <= o.arc / 2]
        if not hold:
            problems.append(f"{kind} cut {c} has no opening")
            continue
        o = min(hold, key=lambda o: abs(0.5 * (o.x0 + o.x1) - xm) + _circ(o.y - c.y, P))
        left.remove(o)
        bx, by, barc = _bounds(d, tube, c, eps, kind, P)
        for what, dev, bound in (("x0", abs(c.x0 - o.x0), bx), ("x1", abs(c.x1 - o.x1), bx),
                                 ("length", abs((c.x1 - c.x0) - (o.x1 - o.x0)), 2 * bx),
                                 ("y", _circ(c.y - o.y, P), by), ("arc", abs(c.arc - o.arc), barc)):
            if dev > bound:
                problems.append(f"{kind} cut at X {c.x0:.4f}: {what} off by {dev:.3g} > {bound:.3g}")
    problems += [f"opening {o} is not cut by the {kind}" for o in left]
    return problems


@pytest.mark.parametrize("tube", ["outer", "inner"])
@pytest.mark.parametrize("name", CASES)
def test_laser_cuts_are_the_mesh_openings(cases, name, tube):
    d, stls, files, meshes = cases[name]
    stl, flip = stls[tube]
    openings, _, eps = stl_openings(d, tube, stl, flip)
    job = laser_job(d, tube)
    s, P = job.settings, job.circumference  # the files' unwrap (the STL's perimeter is float32)
    assert len(openings) == len(job.notches) > 0  # every notch row and transmission cut of this tube
    problems = []
    for fname in (f"{tube}.dxf", f"{tube}.r12.dxf"):
        problems += _compare(d, tube, dxf_cuts(files[fname], P, s.electropolish_mm), openings, P, eps, "dxf")
    nc = gcode_cuts(files[f"{tube}.nc"].decode(), P, job, s.electropolish_mm + s.kerf_mm / 2)
    problems += _compare(d, tube, nc, openings, P, eps, "nc")
    assert problems == []
    # the build's own check (C611) agrees
    v = verify_laser_files(d, tube, getattr(meshes, tube), {k: b for k, b in files.items() if k.startswith(tube)})
    assert v.holds and v.openings == len(openings), v.problems


# --------------------------------------------------------------------------- the check itself


def _moved(n, dx):
    """A cut moved by dx mm along X."""
    x0, x1, y0, y1, r = n.outline
    return dataclasses.replace(n, x_start=n.x_start + dx, outline=(x0 + dx, x1 + dx, y0, y1, r),
                               contour=tuple((x + dx, y, b) for x, y, b in n.contour))


def _shifted_transmission(design, tube, dx):
    """The laser job of ``tube`` with its transmission cuts moved by dx mm along X (the issue's defect
    for dx = −inner_extension on the inner tube)."""
    job = laser_job(design, tube)
    return dataclasses.replace(job, notches=tuple(_moved(n, dx) if n.kind == "transmission" else n
                                                  for n in job.notches))


def test_c611_fails_the_20_mm_transmission_shift(cases):
    """Segment 2's inner transmission cut 20 mm proximal (issue 18, item 0): 20 pairs land on uncut
    tube and 20 pairs of openings stay uncut, in the DXF and the G-code alike; the same job as
    written passes."""
    d, _, _, meshes = cases[f"{ROBOT}:seg2"]
    bad = _shifted_transmission(d, "inner", -d.inner_extension)
    files = {"inner.dxf": job_dxf_bytes(bad), "inner.nc": job_gcode_text(bad).encode()}
    v = verify_laser_files(d, "inner", meshes.inner, files)
    assert not v.holds
    for f in v.files:
        pairs_off = math.ceil(d.inner_extension / (d.extras["transmission"].h + d.extras["transmission"].gap))
        assert f.cuts - f.matched == 2 * pairs_off  # both cuts of every pair on uncut tube
        assert sum("is not cut" in p for p in f.problems) == 2 * pairs_off
    from cppr_fab.checks import laser_checks

    (c,) = laser_checks({"inner": v})
    assert c.status == "fail" and c.code == "C611" and "has no opening there in the mesh" in c.message


@pytest.mark.parametrize("dx", [2e-4, -2e-4])
def test_c611_fails_a_cut_moved_beyond_the_bound(cases, dx):
    """Transmission cuts moved by 0.2 µm: inside their openings, so matched, but X is off by more than
    the DXF's rounding bound (and than the G-code's 50 µm: a 2e-4 mm move is 4 such units)."""
    d, _, _, meshes = cases[f"{ROBOT}:seg2"]
    bad = _shifted_transmission(d, "outer", dx)
    v = verify_laser_files(d, "outer", meshes.outer, {"outer.dxf": job_dxf_bytes(bad),
                                                        "outer.nc": job_gcode_text(bad).encode()})
    assert not v.holds and not v.problems
    assert all(f.quantity in ("x0", "x1") and f.share > 1 for f in v.files)


def test_c611_fails_a_missing_notch(cases):
    d, _, files, meshes = cases["table1_nitinol"]
    job = laser_job(d, "outer")
    fewer = dataclasses.replace(job, notches=job.notches[1:])
    v = verify_laser_files(d, "outer", meshes.outer, {"outer.dxf": job_dxf_bytes(fewer)})
    assert not v.holds and len(v.problems) == 1 and "is not cut" in v.problems[0]


def test_the_unfixed_job_would_fail(cases, monkeypatch):
    """The defect itself, not a copy: the transmission cuts without the inner tube's shift (the job
    before issue 18's fix), written through the real writers, fail C611 on segment 2's inner tube."""
    d, _, _, meshes = cases[f"{ROBOT}:seg2"]
    original = laser_job_module._transmission_cuts

    def unshifted(design, tube, s, first):  # X = the pattern's z on both tubes, as before the fix
        dx = -design.inner_extension if tube == "inner" else 0.0
        return [_moved(n, dx) for n in original(design, tube, s, first)]

    monkeypatch.setattr(laser_job_module, "_transmission_cuts", unshifted)
    from cppr_fab.fabrication import laser

    files = {"inner.dxf": laser.dxf_bytes(d, "inner"), "inner.nc": laser.gcode_text(d, "inner").encode()}
    assert not verify_laser_files(d, "inner", meshes.inner, files).holds


# --------------------------------------------------------------------------- the robot build


@pytest.fixture(scope="module")
def robot_build(tmp_path_factory):
    out = tmp_path_factory.mktemp("crosscheck")
    res = build_robot(parse_robot(template(ROBOT)), out, figures=False, workspace_samples=512, step=False)
    return out / ROBOT, res


@pytest.mark.parametrize("k", [1, 2])
def test_robot_build_files_match_their_stl_and_pass_c611(robot_build, cases, k):
    """The files the robot build wrote (the issue's reproduction: segment 2's inner.dxf and inner.nc)
    match the STLs it wrote, the build's C611 passes for both tubes, and the laser files are the
    bytes a second, separate making of the same design gives (deterministic)."""
    folder, res = robot_build
    seg = folder / f"{ROBOT}_seg{k}"
    rep = json.loads((seg / "report.json").read_text())
    c611 = [c for c in rep["checks"] if c["code"] == "C611"]
    assert [c["extra"]["tube"] for c in c611] == ["outer", "inner"]
    assert all(c["status"] == "pass" for c in c611) and res.failures == []
    d, _, files, _ = cases[f"{ROBOT}:seg{k}"]
    for tube in ("outer", "inner"):
        flip = rep["tubes"][tube]["print_pose"]["turned_over"]
        openings, _, eps = stl_openings(d, tube, (seg / f"{tube}.stl").read_bytes(), flip)
        job = laser_job(d, tube)
        s, P = job.settings, job.circumference
        dxf = (seg / f"{tube}.dxf").read_bytes()
        nc = (seg / f"{tube}.nc").read_text()
        assert dxf == files[f"{tube}.dxf"] and nc.encode() == files[f"{tube}.nc"]
        assert _compare(d, tube, dxf_cuts(dxf, P, s.electropolish_mm), openings, P, eps, "dxf") == []
        got = gcode_cuts(nc, P, job, s.electropolish_mm + s.kerf_mm / 2)
        assert _compare(d, tube, got, openings, P, eps, "nc") == []
        if k == 2 and tube == "inner":
            # issue 18's numbers: the first transmission cut's outline starts at X = 34.856 mm
            # (z = 14.856 mm in the design frame, + inner_extension 20 mm), notch 1 at X = 142
            first = min(o.x0 for o in openings)
            assert first == pytest.approx(d.extras["transmission"].z_bases()[0] + d.inner_extension, abs=1e-4)
            assert rep["laser"]["verified"]["inner"]["holds"] is True


@pytest.mark.parametrize("laser", [{"controller": "grbl"}, {"controller": "grbl", "rotary_axis": "Y",
                                                             "feed_mode": "surface", "dxf_seam": "extend"}])
def test_grbl_programs_and_extended_seams_match_the_mesh(laser):
    """The GRBL pierce (G1 without motion, M3 dwell, M4 cut) is one burn per notch to both readers,
    and a DXF whose seam-crossing notches run past Y = 0 (``extend``) reads as the same openings."""
    data = template("table1_nitinol")
    data["fabrication"].setdefault("laser", {}).update(laser)
    d = resolve(parse_design(data)).design
    meshes = geometry.build_meshes(d)
    files, verified = _laser_files(d, meshes, r12=False)
    for tube in ("outer", "inner"):
        assert verified[tube].holds, verified[tube].problems
        flip = placement.backbones_down(d, tube)
        openings, _, eps = stl_openings(d, tube, geometry.stl_bytes(geometry.print_pose(getattr(meshes, tube), flip=flip)),
                                        flip)
        job = laser_job(d, tube)
        s, P = job.settings, job.circumference
        got = gcode_cuts(files[f"{tube}.nc"].decode(), P, job, s.electropolish_mm + s.kerf_mm / 2)
        assert len(got) == len(job.notches)
        assert _compare(d, tube, got, openings, P, eps, "nc") == []
        assert _compare(d, tube, dxf_cuts(files[f"{tube}.dxf"], P, s.electropolish_mm), openings, P, eps, "dxf") == []
