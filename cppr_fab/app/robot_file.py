"""Design files with ``"segments"``: robots of nested tube pairs (format 1).

Each segment is completed with the shared top-level keys (section, material, strain_design,
fabrication, ridges, resolution, description) and validated and loaded as a single-segment design
by :func:`design_file.parse_design`, so it keeps every single-segment rule and bound. Problems are
renamed to the segment's field (``segments[1].outer_tube.od``). Across segments: segment k + 1's
tubes must nest inside segment k's inner tube, and transmissions belong to segments after the first.
A file without ``segments`` is a single-segment design and means exactly what it always meant.
"""

from __future__ import annotations

import dataclasses
import json
import math
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

from cppr_fab.app import design_file
from cppr_fab.app.json_reader import field_path, read_json
from cppr_fab.model.errors import DesignError, Problem
from cppr_fab.model.robot import Robot, Segment, robot_of
from cppr_fab.model.transmission import TransmissionSpec

SHARED = ("section", "hexagon_od", "material", "fabrication", "ridges", "resolution", "description")
OWN = ("outer_tube", "inner_tube", "material", "notches", "target", "desired_curve", "base_length",
       "tip_length", "inner_extension", "actuation", "calibration")


@lru_cache(maxsize=1)
def schema() -> dict:
    text = resources.files("cppr_fab").joinpath("schema/robot.schema.json").read_text("utf-8")
    return json.loads(text)


def segment_name(name: str, k: int, m: int) -> str:
    """Output name of segment k (0-based) of m: the robot's name for one segment."""
    return name if m == 1 else f"{name}_seg{k + 1}"


def segment_data(data: dict, k: int) -> dict:
    """The single-segment design file that segment k of ``data`` is (shared keys filled in)."""
    seg = data["segments"][k]
    out: dict[str, Any] = {"format": data["format"], "name": segment_name(data["name"], k, len(data["segments"]))}
    out.update({key: data[key] for key in SHARED if key in data})
    if "strain_design" in seg or "safety_factor" in seg:
        out.update({key: seg[key] for key in ("strain_design", "safety_factor") if key in seg})
    else:
        out.update({key: data[key] for key in ("strain_design", "safety_factor") if key in data})
    out.update({key: seg[key] for key in OWN if key in seg})
    return out


def _rename(p: Problem, k: int, seg: dict) -> Problem:
    head = p.field.split(".")[0].split("[")[0]
    own = head in OWN and (head != "material" or "material" in seg) or head == "notches|target"  # both segment keys
    if head in ("strain_design", "safety_factor", "strain_design|safety_factor") and (
            "strain_design" in seg or "safety_factor" in seg):
        own = True
    return Problem(f"segments[{k}].{p.field}", p.message, p.value) if own else p


def _transmission(spec: dict | None) -> TransmissionSpec | None:
    if spec is None:
        return None
    kw = {k: spec[k] for k in ("h", "gap", "margin", "share_max", "strain_limit", "g_outer", "g_inner") if k in spec}
    if "step_deg" in spec:
        kw["step"] = math.radians(spec["step_deg"])
    return TransmissionSpec(**kw)


def parse_robot(data: Any) -> Robot:
    """Validate a decoded design file and return the robot it describes (one segment for a file
    without ``segments``). Raises DesignError listing every problem."""
    if not (isinstance(data, dict) and "segments" in data):
        return robot_of(design_file.parse_design(data))
    import jsonschema

    problems = []
    for err in jsonschema.Draft202012Validator(schema()).iter_errors(data):
        field = field_path(err.absolute_path)
        if err.validator == "additionalProperties":
            allowed = sorted(err.schema.get("properties", {}))
            for key in sorted(set(err.instance) - set(allowed)):
                problems.append(Problem(field_path([*err.absolute_path, key]),
                                        f"unknown key; allowed here: {', '.join(allowed)}"))
        elif err.validator == "required":
            missing = err.message.split("'")[1] if "'" in err.message else err.message
            problems.append(Problem(field_path([*err.absolute_path, missing]), "required key is missing"))
        else:
            problems.append(Problem(field, design_file._describe(err),
                                    err.instance if design_file._scalar(err.instance) else None))
    if problems:
        raise DesignError(problems)
    designs = []
    for k, seg in enumerate(data["segments"]):
        try:
            designs.append(design_file.parse_design(segment_data(data, k)))
        except DesignError as e:
            problems += [_rename(p, k, seg) for p in e.problems]
            designs.append(None)
        if "transmission" in seg and k == 0:
            problems.append(Problem("segments[0].transmission", "only segments after the first run through "
                                    "another segment's bending region"))
    later = [d for d in designs[1:] if d is not None]  # every segment after the first carries a transmission
    shapes = sorted({d.outer.section.shape for d in later} - {"circle"})
    if shapes and any(d.fabrication.method == "laser" for d in later):
        problems.append(Problem("fabrication.method", f"a laser-cut robot of more than one segment needs circular "
                                f"tubes, not {' or '.join(shapes)}: the laser files lay each transmission cut out by "
                                "the removed perimeter of a cut across flats, which a flat cut turned onto the "
                                "section's corners (a hexagon's at 90°, a square's at 45°) is not; print it "
                                "(\"method\": \"print\") or use \"section\": \"circle\"", later[0].fabrication.method))
    for k in range(1, len(designs)):
        a, b = designs[k - 1], designs[k]
        if a is None or b is None:
            continue
        bore = a.inner.section.inner_half_extent
        if b.outer.section.half_extent >= bore:
            problems.append(Problem(f"segments[{k}].outer_tube.od", f"segment {k + 1}'s outer tube does not nest in "
                                    f"segment {k}'s inner tube: its half extent {b.outer.section.half_extent:.6g} mm "
                                    f"must be below that bore's {bore:.6g} mm", b.outer.od))
        if b.base_length <= a.base_length:
            problems.append(Problem(f"segments[{k}].base_length", f"must be beyond segment {k}'s base_length "
                                    f"{a.base_length:.6g} mm (segments are listed proximal first)", b.base_length))
    z0 = data.get("actuation", {}).get("z0_range")
    if z0 is not None and not z0[0] <= z0[1]:
        problems.append(Problem("actuation.z0_range", "must be [min, max] with min ≤ max", list(z0)))
    loaded = {}
    if all(d is not None for d in designs):
        try:
            loaded = _loads(data, designs)
        except DesignError as e:
            problems += e.problems
    if problems:
        raise DesignError(design_file._unique(problems))
    if len(designs) == 1 and loaded:  # a one-segment robot is checked and built as its single pair
        designs = [dataclasses.replace(designs[0], extras={**designs[0].extras, **loaded})]
    segments = tuple(Segment(design=d, transmission=_transmission(s.get("transmission")))
                     for d, s in zip(designs, data["segments"]))
    extras = {"description": data["description"]} if "description" in data else {}
    extras.update(loaded)
    return Robot(name=data["name"], segments=segments, z0_range=None if z0 is None else (float(z0[0]), float(z0[1])),
                 lumen_min=data.get("lumen_min_mm"), extras=extras)


def _loads(data: dict, designs) -> dict:
    """The robot's ``loads``/``requirements`` (docs/loads.md, "Robot files") as extras; every tube's
    material for gravity, ``at_mm`` within the last segment's length. ``min_capacity_N`` needs a
    one-segment robot: the robot's capacity costs seconds per joint set (checks/robot_capacity.py).
    ``at_mm`` is held to the robot's length once its notch tables are known
    (:func:`checks.robot_load_cases.arc_problems`)."""
    from cppr_fab.app.load_cases import load_cases

    mats = [m for d in designs for m in (d.outer.material, d.inner.material)]
    tubes = [f"segment {k + 1} {t}" for k in range(len(designs)) for t in ("outer", "inner")]
    out = load_cases(data, mats, tubes)
    if len(designs) > 1 and "min_capacity_N" in data.get("requirements", {}):
        raise DesignError([Problem("requirements.min_capacity_N", "only for a one-segment robot: the capacity of a "
                                   "robot costs seconds per joint set; give min_tip_stiffness_N_mm, or run `cppr-fab "
                                   "stiffness DESIGN --joints FILE` at the joint sets that matter",
                                   data["requirements"]["min_capacity_N"])])
    return out


def load_robot(path: str | Path) -> Robot:
    """Read and validate a design file (with or without ``segments``). Raises DesignError or OSError."""
    return parse_robot(read_json(Path(path)))


# --------------------------------------------------------------------------- writing


def robot_dict(rr) -> dict:
    """A complete robot file for a resolved robot: every segment's notch table, and each
    transmission with its margin and cut sizes fixed, so loading it gives the same robot (the
    ``design`` command writes it)."""
    import math as _m

    first = None
    segments = []
    for k, (seg, spec) in enumerate(zip(rr.segments, rr.robot.segments)):
        d = dataclasses.replace(spec.design, notches=seg.design.notches)  # shared settings as given, not fitted
        full = design_file.design_dict(d)
        if first is None:
            first = full
        own = {key: full[key] for key in OWN if key in full and key != "material"}
        own["strain_design"] = full["strain_design"]
        if seg.pattern is not None:
            pat, t = seg.pattern, spec.transmission or TransmissionSpec()
            margin = min(s.bend_start for s in rr.segments[:k]) - pat.s_start
            own["transmission"] = {"h": pat.h, "gap": pat.gap, "step_deg": round(_m.degrees(pat.step), 9),
                                   "margin": margin, "share_max": t.share_max, "g_outer": pat.g_outer,
                                   "g_inner": pat.g_inner}
            if t.strain_limit is not None:
                own["transmission"]["strain_limit"] = t.strain_limit
        segments.append(own)
    out = {"format": first["format"], "name": rr.robot.name}
    if "description" in rr.robot.extras:
        out["description"] = rr.robot.extras["description"]
    out.update({key: first[key] for key in ("section", "hexagon_od", "fabrication", "ridges", "resolution")
                if key in first})
    if rr.robot.lumen_min is not None:
        out["lumen_min_mm"] = rr.robot.lumen_min
    if rr.robot.z0_range is not None:
        out["actuation"] = {"z0_range": list(rr.robot.z0_range)}
    out["segments"] = segments
    ex = rr.robot.extras
    out.update({k: ex[e] for k, e in (("loads", "loads_spec"), ("requirements", "requirements")) if e in ex})
    return out


def dumps_robot(rr) -> str:
    """Deterministic JSON text of :func:`robot_dict`."""
    return json.dumps(robot_dict(rr), indent=2, ensure_ascii=False, allow_nan=False) + "\n"
