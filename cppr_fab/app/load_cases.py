"""The design file's ``loads`` and ``requirements`` blocks (docs/design-file.md, docs/loads.md).

The schema bounds every number (design.schema.json); this module checks what it cannot express
(unique names, a payload needs gravity, gravity needs both materials' density) and turns the cases
into :class:`cppr_fab.model.loads.LoadCase` values for the C8xx checks.
"""

from __future__ import annotations

from cppr_fab.model.errors import DesignError, Problem


def load_cases(data: dict, materials) -> dict:
    """``loads`` and ``requirements`` (docs/loads.md) as design extras: load cases and the raw blocks.
    ``materials``: the outer and inner tube's (None when unknown). Raises DesignError naming the field."""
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
            for m, tube in zip(materials, ("outer", "inner")):
                if m is not None and m.density is None:
                    problems.append(Problem(f"{field}.gravity_m_s2", f"gravity needs the {tube} tube's density: "
                                            f"material {m.name!r} has no density_g_cm3 (> 0, g/cm³)", list(g)))
        force = [float(v) for v in spec.get("tip_force_N", (0.0, 0.0, 0.0))]
        if "payload_g" in spec:
            force = [f + spec["payload_g"] * 1e-3 * gv for f, gv in zip(force, g)]  # kg × m/s² = N
        tip = ld.PointLoad(force=tuple(force), moment=tuple(float(v) for v in spec.get("tip_moment_Nmm", (0, 0, 0))))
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
