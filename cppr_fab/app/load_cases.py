"""Loads as input: the ``--load``/``--gravity`` options and the design file's ``loads`` and
``requirements`` blocks (docs/design-file.md, docs/loads.md).

The schema bounds every number (design.schema.json); this module checks what it cannot express
(unique names, a payload needs gravity, gravity needs both materials' density) and turns the cases
into :class:`cppr_fab.model.loads.LoadCase` values for the C8xx checks.
"""

from __future__ import annotations

import math

from cppr_fab.model.errors import DesignError, Problem

#: bounds of a --load: each force component (N) and moment component (N·mm)
F_MAX, M_MAX = 1e4, 1e6


class BadOption(ValueError):
    """An option's value is out of its documented range (message names the option)."""


# --------------------------------------------------------------------------- command-line loads


def numbers(text: str, option: str, counts: tuple[int, ...]) -> list[float]:
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise BadOption(f"{option}: expected {' or '.join(map(str, counts))} comma-separated numbers, "
                        f"got {text!r}") from None
    if len(vals) not in counts:
        raise BadOption(f"{option}: expected {' or '.join(map(str, counts))} numbers, got {len(vals)} in {text!r}")
    if not all(math.isfinite(v) for v in vals):
        raise BadOption(f"{option}: expected finite numbers, got {text!r}")
    return vals


def parse_load(spec: str, length: float):
    """A ``--load`` spec as a :class:`loads.PointLoad` (s None for the tip)."""
    from cppr_fab.model import loads as ld

    opt = f"--load {spec}"
    kind, _, rest = spec.partition(":")
    s = None
    if kind == "at":
        s_text, _, rest = rest.partition(":")
        try:
            s = float(s_text)
        except ValueError:
            raise BadOption(f"{opt}: at:S:... needs an arc length S in mm, got {s_text!r}") from None
        if not (math.isfinite(s) and 0.0 <= s <= length):
            raise BadOption(f"{opt}: arc length S = {s_text} mm is outside the robot: 0 ≤ S ≤ {length:.6g} mm")
    elif kind != "tip":
        raise BadOption(f"{opt}: expected tip:FX,FY,FZ[,MX,MY,MZ] or at:S:FX,FY,FZ[,MX,MY,MZ]")
    v = numbers(rest, opt, (3, 6))
    if max(map(abs, v[:3])) > F_MAX or max(map(abs, v[3:]), default=0.0) > M_MAX:
        raise BadOption(f"{opt}: force components within ±{F_MAX:g} N and moments within ±{M_MAX:g} N·mm")
    return ld.PointLoad(force=tuple(v[:3]), moment=tuple(v[3:]) if len(v) == 6 else (0.0, 0.0, 0.0), s=s)


def parse_gravity(text: str | None):
    if text is None:
        return None
    v = numbers(text, "--gravity", (3,))
    if math.hypot(*v) > 1000.0:
        raise BadOption(f"--gravity: |g| must be ≤ 1000 m/s², got {math.hypot(*v):.6g}")
    return tuple(v)


def robot_gravity(rr, text: str | None):
    """``--gravity`` for robot ``rr``: :func:`parse_gravity`, and every segment's tubes must have a
    density when g is not zero (BadOption naming the segment and tube otherwise)."""
    from cppr_fab.model import loads as ld

    g = parse_gravity(text)
    if g is not None and any(g):
        for i, seg in enumerate(rr.segments):
            for tube, name in ((seg.design.outer, "outer"), (seg.design.inner, "inner")):
                try:
                    ld.density(tube.material, name)
                except ValueError as e:
                    raise BadOption(f"--gravity: segment {i + 1}: {e}") from None
    return g


def int_option(text, option, lo, hi, default):
    if text is None:
        return default
    try:
        v = int(text)
    except ValueError:
        raise BadOption(f"{option}: expected a whole number {lo}-{hi}, got {text!r}") from None
    if not lo <= v <= hi:
        raise BadOption(f"{option}: expected a whole number {lo}-{hi}, got {v}")
    return v


# --------------------------------------------------------------------------- design-file loads


def load_cases(data: dict, materials, tubes=("outer", "inner"), length: float | None = None) -> dict:
    """``loads`` and ``requirements`` (docs/loads.md) as design extras: load cases and the raw blocks.
    ``materials``: every tube's (None when unknown), named by ``tubes``; ``length``: the robot's (mm),
    which an ``at_mm`` arc length must not pass (robot files only). Raises DesignError naming the field."""
    from cppr_fab.model import loads as ld

    out: dict = {}
    problems: list[Problem] = []
    cases, names = [], set()
    for i, spec in enumerate(data.get("loads", ())):
        field = f"loads[{i}]"
        if spec["name"] in names:
            problems.append(Problem(f"{field}.name", "load case names must be unique", spec["name"]))
        names.add(spec["name"])
        g = spec.get("gravity_m_s2")
        if "payload_g" in spec and g is None:
            problems.append(Problem(f"{field}.payload_g", "a payload needs gravity_m_s2 (its weight's direction)",
                                    spec["payload_g"]))
            continue
        if g is not None and any(g):
            for m, tube in zip(materials, tubes):
                if m is not None and m.density is None:
                    problems.append(Problem(f"{field}.gravity_m_s2", f"gravity needs the {tube} tube's density: "
                                            f"material {m.name!r} has no density_g_cm3 (> 0, g/cm³)", list(g)))
        force = [float(v) for v in spec.get("tip_force_N", (0.0, 0.0, 0.0))]
        if "payload_g" in spec:
            force = [f + spec["payload_g"] * 1e-3 * gv for f, gv in zip(force, g)]  # kg × m/s² = N
        at = spec.get("at_mm")
        if at is not None and length is not None and not 0.0 <= at <= length:
            problems.append(Problem(f"{field}.at_mm", f"the arc length is outside the robot: 0 ≤ at_mm ≤ "
                                    f"{length:.6g} mm (its last segment's length)", at))
        tip = ld.PointLoad(force=tuple(force), moment=tuple(float(v) for v in spec.get("tip_moment_Nmm", (0, 0, 0))),
                           s=None if at is None else float(at))
        cases.append(ld.LoadCase(points=(tip,), gravity=None if g is None else tuple(float(v) for v in g),
                                 name=spec["name"]))
    if "loads" in data:
        out["loads"] = tuple(cases)
        out["loads_spec"] = [dict(spec) for spec in data["loads"]]
    if "requirements" in data:
        out["requirements"] = dict(data["requirements"])
    if problems:
        raise DesignError(problems)
    return out


def load_cases_dict(design) -> dict:
    """The design file's ``loads``/``requirements`` blocks again (design.resolved.json)."""
    ex = design.extras
    return {k: ex[e] for k, e in (("loads", "loads_spec"), ("requirements", "requirements")) if e in ex}
