"""SPACE.json, the design space ``cppr-fab explore`` searches: validation and the :class:`Space` it
describes (docs/explore.md; schema ``schema/space.schema.json``).

Loading checks the structure against the schema, then what the schema cannot say: the base is a
valid single-segment design, each variable applies to it (``target.*`` needs a target base,
``notches.c`` a notch table, ``target.curve.tip_angle_deg`` an arc), each range is not empty and
its ends (and each choice) are values the design file accepts at that path, the tube stock holds a
nesting pair, the objectives and constraints can be computed for this base, and each constraint's
bounds are ordered (min ≤ max). Every problem is collected into one :class:`SpaceError` naming the
field (``variables.target.beta.range``, ``constraints[0].min``); nothing is clamped.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

from cppr_fab.app.explore_eval import OBJECTIVES, Region, candidate_design
from cppr_fab.app.json_reader import field_path, plain, read_json
from cppr_fab.model.errors import DesignError, Problem

#: most candidates a grid may hold (the sampler's count has the same bound in the schema)
MAX_CANDIDATES = 1_000_000


#: objectives a robot's evaluation does not give (explore_eval._evaluate_robot)
_SINGLE_ONLY = ("workspace.area_mm2", "q_design", "tau_design_N", "target_fit.max_position_error_mm",
                "laser.beam_on_time_s", "laser.tubes.outer.beam_on_time_s", "laser.tubes.inner.beam_on_time_s",
                "stiffness.tip_design_N_mm", "stiffness.capacity_N", "stiffness.capacity_warn_N")


class SpaceError(DesignError):
    kind = "invalid space"


@dataclass(frozen=True)
class Variable:
    """One varied design-file path: a continuous ``range`` (lo, hi; ``steps`` for the grid), an
    integer range (every integer in [lo, hi]) or a tuple of ``choices`` (tubes: outer/inner pairs)."""

    path: str
    kind: str  # "range" | "integer" | "choices"
    lo: float = 0.0
    hi: float = 0.0
    steps: int = 5
    choices: tuple = ()

    @property
    def size(self) -> int:
        """Values the full grid takes."""
        if self.kind == "choices":
            return len(self.choices)
        return int(self.hi - self.lo) + 1 if self.kind == "integer" else self.steps


@dataclass(frozen=True)
class Objective:
    path: str
    goal: str  # "min" | "max"


@dataclass(frozen=True)
class Constraint:
    """A bound a feasible candidate keeps: ``min`` ≤ the value at ``path`` ≤ ``max`` (either may be
    None), in the path's units (:data:`~cppr_fab.app.explore_eval.OBJECTIVES`)."""

    path: str
    min: float | None = None
    max: float | None = None

    def holds(self, value: float | None) -> bool:
        """Whether ``value`` keeps the bounds; a null value (not computed, does not apply) never does."""
        return value is not None and (self.min is None or value >= self.min) and (self.max is None or value <= self.max)

    def violation(self, value: float | None) -> float:
        """How far ``value`` is outside the bounds, relative to the bound's size (0 when it holds, 1
        for a null value): (min − v) / max(|min|, 1e-12) or (v − max) / max(|max|, 1e-12)."""
        if value is None:
            return 1.0
        out = 0.0
        if self.min is not None and value < self.min:
            out = (self.min - value) / max(abs(self.min), 1e-12)
        if self.max is not None and value > self.max:
            out = (value - self.max) / max(abs(self.max), 1e-12)
        return out

    def describe(self) -> str:
        """``path ≥ min``, ``path ≤ max`` or ``min ≤ path ≤ max``."""
        if self.max is None:
            return f"{self.path} ≥ {self.min:g}"
        if self.min is None:
            return f"{self.path} ≤ {self.max:g}"
        return f"{self.min:g} ≤ {self.path} ≤ {self.max:g}"


@dataclass(frozen=True)
class Space:
    name: str
    base: dict
    variables: tuple[Variable, ...]
    sampler: dict
    objectives: tuple[Objective, ...]
    region: Region | None
    workspace_samples: int
    top: int
    constraints: tuple[Constraint, ...] = ()


@lru_cache(maxsize=1)
def schema() -> dict:
    return json.loads(resources.files("cppr_fab").joinpath("schema/space.schema.json").read_text("utf-8"))


def _schema_problems(data: Any) -> list[Problem]:
    import jsonschema

    from cppr_fab.app.design_file import _branch_error, _describe

    validator = jsonschema.Draft202012Validator(schema())
    out = []
    for err in sorted(validator.iter_errors(data), key=lambda e: list(map(str, e.absolute_path))):
        if err.validator == "anyOf" and "errorMessage" in err.schema:  # the schema's own words
            out.append(Problem(field_path(err.absolute_path), err.schema["errorMessage"]))
            continue
        if err.validator == "oneOf" and err.context:
            err = _branch_error(err)
        if err.validator == "additionalProperties":
            allowed = sorted(err.schema.get("properties", {}))
            for key in sorted(set(err.instance) - set(allowed)):
                var = list(err.absolute_path) == ["variables"]
                out.append(Problem(field_path([*err.absolute_path, key]), f"{'unknown variable' if var else 'unknown key'}; "
                                   f"allowed here: {', '.join(allowed)}" + (" (a robot: segments[k].<path>)" if var else "")))
            continue
        if err.validator == "required":
            missing = err.message.split("'")[1] if "'" in err.message else err.message
            out.append(Problem(field_path([*err.absolute_path, missing]), "required key is missing"))
            continue
        shown = err.instance if isinstance(err.instance, (int, float, str)) else None
        out.append(Problem(field_path(err.absolute_path), _describe(err), shown))
    return out


_SEGMENT = re.compile(r"^segments\[(\d+)\]\.(.+)$")


def _applies(path: str, base: dict) -> str | None:
    """Why ``path`` cannot vary on ``base`` (None when it can)."""
    m = _SEGMENT.match(path)
    if "segments" in base and m is None and path != "strain_design":
        return "a robot base varies its segments: segments[k]." + path + " (k from 0), or the shared strain_design"
    if m is not None:
        if "segments" not in base:
            return "the base design has one segment: vary " + m.group(2)
        k = int(m.group(1))
        if k >= len(base["segments"]):
            return f"the base robot has {len(base['segments'])} segments (k from 0)"
        return _applies(m.group(2), base["segments"][k])
    if path.startswith("target.") and "target" not in base:
        return "the base design has a notch table, not a target: only target designs have " + path
    if path == "notches.c" and "notches" not in base:
        return "the base design is a target design: its c is beta·L/n (vary target.beta)"
    curve = base.get("target", {}).get("curve", {})
    if path == "target.curve.tip_angle_deg" and curve.get("type") != "arc":
        return "only an arc target has a tip angle to vary"
    if path == "target.curve.length" and curve.get("type") not in ("arc", "curvature"):
        return "a points curve has no length to vary; use an arc or curvature curve"
    return None


def _design_problems(base: dict, path: str, value: Any, field: str) -> list[Problem]:
    """The design file's own verdict on ``value`` at ``path``: its problems at that path."""
    from cppr_fab.app.robot_file import parse_robot

    try:
        parse_robot(candidate_design(base, {path: value}))
    except DesignError as e:
        head = path[: -len("tubes")]
        keys = (f"{head}outer_tube", f"{head}inner_tube") if path.split(".")[-1] == "tubes" else (path,)
        return [Problem(field, f"the design file refuses {json.dumps(value)}: {p.field}: {p.message}")
                for p in e.problems if p.field.startswith(keys)]
    return []


def _pairs(spec: dict) -> tuple:
    """The nesting outer/inner pairs of a stock list: diametral gap (bore − inner OD) within the window."""
    lo, hi = spec.get("min_gap_mm", 0.0), spec["max_gap_mm"]
    out = []
    for o in spec["stock"]:
        for i in spec["stock"]:
            gap = (o["od"] - 2 * o["wall"]) - i["od"]
            if gap > 0 and lo <= gap <= hi:
                out.append({"outer": {"od": o["od"], "wall": o["wall"]}, "inner": {"od": i["od"], "wall": i["wall"]}})
    return tuple(out)


def _variable(path: str, spec: dict, base: dict, problems: list[Problem]) -> Variable | None:
    field = f"variables.{path}"
    why = _applies(path, base)
    if why:
        problems.append(Problem(field, why))
        return None
    if path.split(".")[-1] == "tubes":
        choices = tuple(spec["choices"]) if "choices" in spec else _pairs(spec)
        if not choices:
            problems.append(Problem(f"{field}.stock", f"no pair of the stock nests with a diametral gap in "
                                    f"[{spec.get('min_gap_mm', 0)}, {spec['max_gap_mm']}] mm"))
            return None
        choices = tuple({w: {"od": c[w]["od"], "wall": c[w]["wall"]} for w in ("outer", "inner")} for c in choices)
        for k, c in enumerate(choices):
            problems += _design_problems(base, path, c, f"{field}.choices[{k}]" if "choices" in spec else f"{field}.stock")
        return Variable(path, "choices", choices=choices)
    if "choices" in spec:
        for k, v in enumerate(spec["choices"]):
            problems += _design_problems(base, path, v, f"{field}.choices[{k}]")
        return Variable(path, "choices", choices=tuple(spec["choices"]))
    lo, hi = spec["range"]
    if not lo < hi:
        problems.append(Problem(f"{field}.range", "empty range: give [low, high] with low < high", [lo, hi]))
        return None
    for k, v in enumerate((lo, hi)):
        problems += _design_problems(base, path, v, f"{field}.range[{k}]")
    kind = "integer" if path.endswith("target.n") else "range"
    return Variable(path, kind, lo=lo, hi=hi, steps=spec.get("steps", 5))


def parse_space(data: Any) -> Space:
    """Validate a decoded SPACE.json; raises :class:`SpaceError` listing every problem."""
    from cppr_fab.app.robot_file import parse_robot

    if not isinstance(data, dict):
        raise SpaceError(Problem("(space)", "a space file is one JSON object {...}"))
    data, problems = plain(data)
    problems = problems or _schema_problems(data)
    if problems:
        raise SpaceError(problems)
    base = data["base"]
    try:
        parse_robot(base)
    except DesignError as e:
        raise SpaceError([Problem(f"base.{p.field}", p.message, p.value) for p in e.problems]) from None
    variables = [_variable(p, s, base, problems) for p, s in data["variables"].items()]
    objectives = []
    for k, o in enumerate(data["objectives"]):
        path = o["path"]
        if path in [x.path for x in objectives]:
            problems.append(Problem(f"objectives[{k}].path", "repeats an earlier objective", path))
        problems += _path_problems(path, f"objectives[{k}].path", data, base)
        objectives.append(Objective(path, o.get("goal", OBJECTIVES[path][2])))
    constraints = []
    for k, c in enumerate(data.get("constraints", [])):
        path = c["path"]
        if path in [x.path for x in constraints]:
            problems.append(Problem(f"constraints[{k}].path", "repeats an earlier constraint's path (give min and "
                                    "max in one)", path))
        problems += _path_problems(path, f"constraints[{k}].path", data, base)
        if "min" in c and "max" in c and not c["min"] <= c["max"]:
            problems.append(Problem(f"constraints[{k}].min", f"must not be above max ({c['max']}): nothing could "
                                    "be feasible", c["min"]))
        constraints.append(Constraint(path, c.get("min"), c.get("max")))
    sampler = {**{"seed": 0, "population": 20}, **data["sampler"]}
    if sampler["type"] == "grid" and not problems:
        total = 1
        for v in variables:
            total *= v.size
        if total > MAX_CANDIDATES:
            problems.append(Problem("sampler", f"the full grid holds {total:,} candidates (at most {MAX_CANDIDATES:,}):"
                                    " fewer steps or a sobol/lhs sampler"))
    region = None
    if "target_region" in data:
        region, more = _region(data["target_region"])
        problems += more
    if problems:
        raise SpaceError(problems)
    return Space(name=data["name"], base=base, variables=tuple(variables), sampler=sampler,
                 objectives=tuple(objectives), region=region, workspace_samples=data.get("workspace_samples", 1024),
                 top=data.get("top", 10), constraints=tuple(constraints))


def _path_problems(path: str, field: str, data: dict, base: dict) -> list[Problem]:
    """Why an objective's or constraint's ``path`` cannot be computed for this space (none: [])."""
    out = []
    if path == "workspace.target_coverage" and "target_region" not in data:
        out.append(Problem(field, "needs a target_region to cover", path))
    if path in _SINGLE_ONLY and "segments" in base:
        out.append(Problem(field, "is defined for a single tube pair, not a robot", path))
    if (path.startswith("laser.") and "segments" not in base
            and base.get("fabrication", {}).get("method") != "laser"):
        out.append(Problem(field, "needs a laser-cut base design "
                           '(fabrication.method "laser"): a printed one has no laser job', path))
    if path == "target_fit.max_position_error_mm" and "target" not in base and "segments" not in base:
        out.append(Problem(field, "needs a target base design (a curve to fit)", path))
    return out


def _region(spec: dict) -> tuple[Region | None, list[Problem]]:
    import numpy as np

    if "points" in spec:
        return Region(tuple(tuple(map(float, p)) for p in spec["points"]), float(spec["tolerance_mm"])), []
    box = spec["box"]
    lo, hi, k = box["min"], box["max"], box.get("steps", 5)
    bad = [Problem("target_region.box.max", f"must be above box.min on every axis (min {lo})", hi)
           ] if not all(a < b for a, b in zip(lo, hi)) else []
    if bad:
        return None, bad
    axes = [np.linspace(a, b, k) for a, b in zip(lo, hi)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return Region(tuple(tuple(float(v) for v in p) for p in grid), float(spec["tolerance_mm"])), []


def load_space(path: Path) -> Space:
    """Read and validate SPACE.json; SpaceError (content, naming the file) or OSError."""
    try:
        return parse_space(read_json(path))
    except DesignError as e:
        raise SpaceError([Problem(f"{path}: {p.field}", p.message, p.value) for p in e.problems]) from None
