"""Design files (JSON, format version 1): validation, loading and writing.

Loading checks the structure against the published JSON Schema (``schema/design.schema.json``)
and then the physics the schema cannot express (walls against radii, the inner tube against the
bore, cut sizes against the tube, strain limits against the material). Every problem found is
collected into one :class:`~cppr_fab.model.errors.DesignError`; nothing is coerced or clamped, and
no required physical quantity gets a default.
"""

from __future__ import annotations

import json
import math
import re
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

from cppr_fab.app.json_reader import field_path as _path, plain, read_json
from cppr_fab.app.load_cases import load_cases, load_cases_dict
from cppr_fab.model import materials
from cppr_fab.model.backbone import backbone_extent
from cppr_fab.app.mesh_budget import mesh_budget_problems
from cppr_fab.model.errors import DesignError, Problem
from cppr_fab.model.values import (
    Actuation,
    ArcCurve,
    Curve,
    CurvatureCurve,
    Design,
    Fabrication,
    Material,
    NotchRow,
    NotchTable,
    PointsCurve,
    Ridges,
    Target,
    Tube,
    TubeSection,
)

FORMAT_VERSION = 1
_GPA = 1000.0


@lru_cache(maxsize=1)
def schema() -> dict:
    """The design-file JSON Schema shipped in the package."""
    text = resources.files("cppr_fab").joinpath("schema/design.schema.json").read_text("utf-8")
    return json.loads(text)


def _ecma_pattern(validator, pattern: str, instance, _schema):
    """``pattern`` as JSON Schema means it (ECMA-262): a final ``$`` matches only at the very end.

    Python's ``$`` also matches before a final newline, so jsonschema's own check lets ``"evil\n"``
    or ``"M3\n"`` (a line break injected into the G-code) through.
    """
    from jsonschema.exceptions import ValidationError

    if not validator.is_type(instance, "string"):
        return
    py = pattern[:-1] + r"\Z" if pattern.endswith("$") and not pattern.endswith(r"\$") else pattern
    if not re.search(py, instance):
        yield ValidationError(f"{instance!r} does not match {pattern!r}")


@lru_cache(maxsize=1)
def _validator():
    """The schema's validator, made once: extending a validator class generates code (attrs), ~3 ms
    of each design file read (explore reads one per candidate)."""
    import jsonschema

    strict = jsonschema.validators.extend(jsonschema.Draft202012Validator, {"pattern": _ecma_pattern})
    return strict(schema())


def _schema_problems(data: Any) -> list[Problem]:
    validator = _validator()
    problems = []
    for err in sorted(validator.iter_errors(data), key=lambda e: list(map(str, e.absolute_path))):
        field = _path(err.absolute_path)
        if err.validator == "oneOf" and not err.absolute_path:
            has_n, has_t = "notches" in data, "target" in data
            msg = ("give either 'notches' (a notch table) or 'target' (a curve to design for), not both"
                   if has_n and has_t else "one of 'notches' (a notch table) or 'target' (a curve) is required")
            problems.append(Problem("notches|target", msg))
            continue
        if err.validator == "oneOf" and err.context:
            err = _branch_error(err)
            field = _path(err.absolute_path)
        if err.validator == "additionalProperties":
            allowed = sorted(err.schema.get("properties", {}))
            extra = sorted(set(err.instance) - set(allowed))
            for key in extra:
                problems.append(Problem(_path([*err.absolute_path, key]),
                                        f"unknown key; allowed here: {', '.join(allowed)}"))
            continue
        if err.validator == "required":
            missing = err.message.split("'")[1] if "'" in err.message else err.message
            problems.append(Problem(_path([*err.absolute_path, missing]), "required key is missing"))
            continue
        shown = err.instance if _scalar(err.instance) and len(str(err.instance)) <= 100 else None
        problems.append(Problem(field, _describe(err), shown))
    return problems


def _branch_error(err):
    """For a failed ``oneOf``, the error of the branch the instance was meant for."""
    inst = err.instance
    # curves: pick the branch whose "type" const matches; materials: string vs object
    for sub in err.context:
        branch = sub.schema_path[0] if sub.schema_path else None
        schema_branch = err.schema["oneOf"][branch] if isinstance(branch, int) else {}
        const = schema_branch.get("properties", {}).get("type", {}).get("const")
        if isinstance(inst, dict) and const is not None and inst.get("type") == const:
            return sub
        if isinstance(inst, dict) and schema_branch.get("type") == "object" and const is None:
            return sub
    from jsonschema.exceptions import best_match

    return best_match(err.context) or err


def _scalar(v) -> bool:
    return isinstance(v, (int, float, str, bool)) or v is None


def _describe(err) -> str:
    s = err.schema
    v = err.validator
    if v in ("minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"):
        lo = s.get("minimum", s.get("exclusiveMinimum"))
        hi = s.get("maximum", s.get("exclusiveMaximum"))
        lo_b = "[" if "minimum" in s else "("
        hi_b = "]" if "maximum" in s else ")"
        rng = f"{lo_b}{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}{hi_b}"
        return f"out of range: allowed {rng}"
    if v == "enum":
        return "must be one of " + ", ".join(json.dumps(x) for x in s["enum"])
    if v == "const":
        return f"must be {json.dumps(s['const'])}"
    if v == "type":
        return f"wrong type: expected {s['type']}"
    if v in ("maxItems", "minItems"):
        return f"{'at most' if v == 'maxItems' else 'at least'} {s[v]} items (got {len(err.instance)})"
    if v in ("maxLength", "minLength"):
        return f"{'at most' if v == 'maxLength' else 'at least'} {s[v]} characters (got {len(err.instance)})"
    if v == "pattern" and list(err.absolute_path) != ["name"]:
        return f"must match {s['pattern']} (the whole text, no line break)"
    if v == "pattern":
        return "only letters, digits, '_', '-' and '.' are allowed, starting with a letter or digit"
    return err.message


# --------------------------------------------------------------------------- physics checks


def _material(spec, field: str, problems: list[Problem]) -> Material | None:
    if isinstance(spec, str):
        m = materials.builtin(spec)
        if m is None:
            problems.append(Problem(field, "unknown material; built-ins: " + ", ".join(sorted(materials.BUILTIN)), spec))
        return m
    return Material(
        name=spec["name"],
        E=spec["E_GPa"] * _GPA,
        strain_max=spec["strain_max"],
        source=spec.get("source", "design file"),
        yield_stress=spec.get("yield_MPa"),
        density=spec.get("density_g_cm3"),
    )


def _tube(data, key: str, shape, hex_od, problems) -> tuple[TubeSection, Material | None]:
    """A tube's section, and its material (None when missing or unknown: a problem is recorded)."""
    spec = data[key]
    section = TubeSection(shape=shape, od=spec["od"], wall=spec["wall"], hexagon_od=hex_od)
    if spec["wall"] >= section.half_extent:
        problems.append(Problem(f"{key}.wall", f"wall must be below the half extent {section.half_extent:.6g} mm "
                                "(the tube would have no bore)", spec["wall"]))
    mat_spec = spec.get("material", data.get("material"))
    if mat_spec is None:
        problems.append(Problem(f"{key}.material", "no material: give 'material' at the top level or in the tube"))
        return section, None
    return section, _material(mat_spec, f"{key}.material" if "material" in spec else "material", problems)


def _curve(spec: dict) -> Curve:
    if spec["type"] == "arc":
        return ArcCurve(length=spec["length"], tip_angle=math.radians(spec["tip_angle_deg"]))
    if spec["type"] == "points":
        return PointsCurve(points=tuple((float(x), float(z)) for x, z in spec["points"]))
    return CurvatureCurve(length=spec["length"], kappa=tuple(float(k) for k in spec["kappa"]))


def _curve_problems(spec: dict, field: str) -> list[Problem]:
    out = []
    if spec["type"] == "points":
        pts = [tuple(p) for p in spec["points"]]
        if pts[0] != (0, 0):
            pts = [(0.0, 0.0), *pts]
        for k in range(1, len(pts)):
            if math.dist(pts[k], pts[k - 1]) <= 1e-9:
                out.append(Problem(f"{field}.points[{k}]", "repeats the previous point (the curve starts at the origin)", list(pts[k])))
        if len(pts) < 3:
            out.append(Problem(f"{field}.points", "need at least two points besides the origin"))
    return out


def _defaults(schema_def: dict) -> dict:
    return {k: v["default"] for k, v in schema_def["properties"].items() if "default" in v}


def parse_design(data: Any) -> Design:
    """Validate a decoded design file and return the :class:`Design` it describes.

    Raises :class:`DesignError` listing every problem (field, value, allowed range). When the
    structure is already wrong, the physics checks still run on whatever parts are well-formed, so
    one run reports as much as it can.
    """
    if not isinstance(data, dict):
        kind = {list: "an array", str: "a string", bool: "true/false", type(None): "null"}.get(type(data), "a number")
        raise DesignError(Problem("(design)", f"a design file is one JSON object {{...}}; this one is {kind}"))
    data, problems = plain(data)
    if problems:
        raise DesignError(problems)
    problems = _schema_problems(data)
    if problems:
        # the physics checks reason from the section and the tubes: only when those are well-formed
        basis = ("section", "hexagon_od", "outer_tube", "inner_tube", "fabrication")
        if isinstance(data, dict) and not any(p.field.startswith(basis) for p in problems):
            try:
                _physics(data, physics := [])
            except DesignError as e:
                physics = e.problems
            except (KeyError, TypeError, ValueError, AttributeError, IndexError, ArithmeticError):
                physics = []  # too malformed to reason about; the schema problems say why
            bad = tuple(p.field for p in problems)
            problems += [p for p in physics if not p.field.startswith(bad)]
        raise DesignError(_unique(problems))
    return _physics(data, problems)


def _physics(data: dict, problems: list[Problem]) -> Design:
    """The checks the schema cannot express, and the Design; raises DesignError on problems."""
    name = str(data.get("name", ""))
    if ".." in name:
        problems.append(Problem("name", "must not contain '..'", name))

    shape = data["section"]
    if "hexagon_od" in data and shape != "hexagon":
        problems.append(Problem("hexagon_od", "only applies to section 'hexagon'", data["hexagon_od"]))
    hex_od = data.get("hexagon_od", "corners")
    so, mo = _tube(data, "outer_tube", shape, hex_od, problems)
    si, mi = _tube(data, "inner_tube", shape, hex_od, problems)

    fab = data["fabrication"]
    method = fab["method"]
    cut = fab.get("cut", "radial" if method == "laser" else "flat")
    if cut == "radial" and shape != "circle":
        problems.append(Problem("fabrication.cut", "radial cuts are defined for circular tubes only; use 'flat'", cut))

    bore = so.inner_half_extent
    if si.half_extent >= bore:
        problems.append(Problem("inner_tube.od", f"inner tube does not fit the outer bore: its half extent "
                                f"{si.half_extent:.6g} mm must be below the bore's {bore:.6g} mm", si.od))

    # strain limit
    strain_max = min(mo.strain_max, mi.strain_max) if mo is not None and mi is not None else None
    if ("strain_design" in data) == ("safety_factor" in data):
        problems.append(Problem("strain_design|safety_factor", "give exactly one of strain_design and safety_factor"))
        eps_fs = float("nan")
    elif "strain_design" in data:
        eps_fs = data["strain_design"]
        if strain_max is not None and eps_fs > strain_max:
            problems.append(Problem("strain_design", f"exceeds the material strain limit {strain_max:.6g}", eps_fs))
    else:
        eps_fs = strain_max / data["safety_factor"] if strain_max is not None else float("nan")

    notches = target = None
    if "notches" in data:
        nt = data["notches"]
        rows = tuple(NotchRow(h=r["h"], g_outer=r["g_outer"], g_inner=r["g_inner"],
                              phi_outer=math.pi if r["phi_outer"] == "pi" else 0.0) for r in nt["rows"])
        notches = NotchTable(c=nt["c"], rows=rows)
        for sec, key in ((so, "g_outer"), (si, "g_inner")):
            limit = backbone_extent(sec, cut)
            what = "the tube's circumference" if cut == "radial" else "the tube's extent across the cut"
            for j, r in enumerate(nt["rows"]):
                if r[key] >= limit:
                    problems.append(Problem(f"notches.rows[{j}].{key}", f"notch {j + 1} is deeper than the tube: "
                                            f"allowed (0, {limit:.6g}) mm, {what}", r[key]))
    else:
        t = data["target"]
        problems += _curve_problems(t["curve"], "target.curve")
        target = Target(curve=_curve(t["curve"]), n=t["n"], beta=t["beta"])
    if "desired_curve" in data:
        problems += _curve_problems(data["desired_curve"], "desired_curve")
    for sec, key in ((so, "outer_tube"), (si, "inner_tube")):
        b = data[key].get("min_backbone_mm")
        extent = backbone_extent(sec, cut)
        if b is not None and b >= extent:
            what = "the tube's circumference" if cut == "radial" else "the tube's extent across the cut"
            problems.append(Problem(f"{key}.min_backbone_mm", f"must be below {what} {extent:.6g} mm "
                                    "(the backbone of the uncut tube): no cut would be possible", b))
    problems += _window_problems(data, fab)

    if problems:
        raise DesignError(_unique(problems))

    outer = Tube(section=so, material=mo, min_backbone=data["outer_tube"].get("min_backbone_mm"))
    inner = Tube(section=si, material=mi, min_backbone=data["inner_tube"].get("min_backbone_mm"))
    od = outer.od
    rid = {"enabled": method == "print", "width": round(0.1 * od, 6), "height": round(0.05 * od, 6),
           "length": round(0.15 * od, 6)}
    rid.update(data.get("ridges", {}))
    walls = min(outer.wall, inner.wall)
    # default chord: mesh sections then match the model within ~2.5 % in I even for 0.15 mm nitinol walls,
    # and the booleans stay within 2 ms per notch per tube (bench_build.py)
    chord = data.get("resolution", {}).get("chord_mm", min(0.005, walls / 30))
    laser = {**_defaults(schema()["$defs"]["laser"]), **fab.get("laser", {})}
    if shape != "circle" and "rotary_axis" not in fab.get("laser", {}):
        laser["rotary_axis"] = "Y"  # A = 360·Y/perimeter is only the true rotation on a circle
    printer = {**_defaults(schema()["$defs"]["printer"]), **fab.get("printer", {})}
    clearance = {"min": 0.4, "max": 0.6} if method == "print" else {"min": 0.05, "max": None}
    clearance.update(fab.get("clearance_mm", {}))
    act = data.get("actuation", {})
    n_notches = len(notches.rows) if notches is not None else target.n
    budget = mesh_budget_problems((outer.section, inner.section), n_notches, chord, rid["enabled"],
                                  "resolution.chord_mm" + ("" if "resolution" in data else " (default)"))
    if budget:
        raise DesignError(budget)
    extras = {"clearance_mm": clearance,
              # which size settings the file gave: the others are defaults, fitted to the rigid parts later
              "given": {"ridges": tuple(sorted(data.get("ridges", {}))),
                        "laser": tuple(sorted(fab.get("laser", {})))},
              **({"calibration": dict(data["calibration"])} if "calibration" in data else {})}  # model/as_built.py
    if "description" in data:
        extras["description"] = data["description"]
    if "desired_curve" in data:
        extras["desired_curve"] = _curve(data["desired_curve"])
    return Design(
        name=data["name"],
        outer=outer,
        inner=inner,
        fabrication=Fabrication(method=method, cut=cut, laser=laser, printer=printer),
        strain_design=eps_fs,
        base_length=data["base_length"],
        tip_length=data.get("tip_length", 0.0),
        inner_extension=data.get("inner_extension", 0.0),
        ridges=Ridges(**rid),
        chord_mm=chord,
        actuation=Actuation(q_min=act.get("q_min"), q_max=act.get("q_max")),
        notches=notches,
        target=target,
        fillet_radius=laser["fillet_radius_mm"],
        extras={**extras, **load_cases(data, (mo, mi))},
    )


def _window_problems(data: dict, fab: dict) -> list[Problem]:
    """Ranges given as a lower and an upper end must not be upside down."""
    out = []
    for field, lo, hi in (("actuation", "q_min", "q_max"), ("fabrication.clearance_mm", "min", "max")):
        w = data.get("actuation", {}) if field == "actuation" else fab.get("clearance_mm", {})
        if lo in w and hi in w and w[lo] > w[hi]:
            out.append(Problem(f"{field}.{lo}", f"is above {field}.{hi} = {w[hi]:g}: give the smaller end as {lo}",
                               w[lo]))
    return out


def _unique(problems: list[Problem]) -> list[Problem]:
    """Problems without repeats (a shared top-level material is reported once), in order."""
    seen, out = set(), []
    for p in problems:
        key = (p.field, p.message)
        if key not in seen:
            seen.add(key)
            out.append(p)
    return out


def load_design(path: str | Path) -> Design:
    """Read and validate a design file. Raises DesignError (bad content) or OSError."""
    return parse_design(read_json(Path(path)))


# --------------------------------------------------------------------------- writing


def _material_dict(m: Material) -> str | dict:
    b = materials.builtin(m.name)
    if b == m:
        return m.name
    out = {"name": m.name, "E_GPa": m.E / _GPA, "strain_max": m.strain_max, "source": m.source}
    if m.yield_stress is not None:
        out["yield_MPa"] = m.yield_stress
    if m.density is not None:
        out["density_g_cm3"] = m.density
    return out


def curve_dict(c: Curve) -> dict:
    if isinstance(c, ArcCurve):
        return {"type": "arc", "length": c.length, "tip_angle_deg": math.degrees(c.tip_angle)}
    if isinstance(c, PointsCurve):
        return {"type": "points", "points": [list(p) for p in c.points]}
    return {"type": "curvature", "length": c.length, "kappa": list(c.kappa)}


def design_dict(design: Design) -> dict:
    """A design file (format 1) for ``design``; with a notch table it is complete and buildable."""
    d = design
    out: dict[str, Any] = {"format": FORMAT_VERSION, "name": d.name}
    if "description" in d.extras:
        out["description"] = d.extras["description"]
    out["section"] = d.shape
    if d.shape == "hexagon":
        out["hexagon_od"] = d.outer.section.hexagon_od
    for key, tube in (("outer_tube", d.outer), ("inner_tube", d.inner)):
        out[key] = {"od": tube.od, "wall": tube.wall, "material": _material_dict(tube.material)}
        if tube.min_backbone is not None:
            out[key]["min_backbone_mm"] = tube.min_backbone
    out["strain_design"] = d.strain_design
    fab = {"method": d.fabrication.method, "cut": d.fabrication.cut, "printer": dict(d.fabrication.printer),
           "clearance_mm": {k: v for k, v in d.extras["clearance_mm"].items() if v is not None}}
    if d.fabrication.method == "laser":
        fab["laser"] = dict(d.fabrication.laser)
    out["fabrication"] = fab
    if d.notches is not None:
        out["notches"] = {"c": d.notches.c, "rows": [
            {"h": r.h, "g_outer": r.g_outer, "g_inner": r.g_inner, "phi_outer": "pi" if r.sign > 0 else 0}
            for r in d.notches.rows]}
        curve = d.target.curve if d.target is not None else d.extras.get("desired_curve")
        if curve is not None:
            out["desired_curve"] = curve_dict(curve)
    else:
        out["target"] = {"curve": curve_dict(d.target.curve), "n": d.target.n, "beta": d.target.beta}
    out["base_length"] = d.base_length
    out["tip_length"] = d.tip_length
    out["inner_extension"] = d.inner_extension
    r = d.ridges
    out["ridges"] = {"enabled": r.enabled, "width": r.width, "height": r.height, "length": r.length}
    out["resolution"] = {"chord_mm": d.chord_mm}
    act = {k: v for k, v in (("q_min", d.actuation.q_min), ("q_max", d.actuation.q_max)) if v is not None}
    if act:
        out["actuation"] = act
    if "calibration" in d.extras:
        out["calibration"] = dict(d.extras["calibration"])
    return {**out, **load_cases_dict(d)}


def dumps(design: Design) -> str:
    """Deterministic JSON text of :func:`design_dict`."""
    return json.dumps(design_dict(design), indent=2, ensure_ascii=False, allow_nan=False) + "\n"
