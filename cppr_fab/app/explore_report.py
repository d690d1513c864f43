"""The end of ``cppr-fab explore``: DIR/pareto/*.json (the non-dominated candidates as complete
notch-table design files that ``build`` accepts), DIR/fig_pareto.png (every pair of objectives,
the front marked) and DIR/explore.md (counts, the figure, the top candidates' table)."""

from __future__ import annotations

from pathlib import Path

from cppr_fab.app.explore_eval import OBJECTIVES, candidate_design
from cppr_fab.app.explore_results import values_of
from cppr_fab.app.space_file import Space


def pareto_design_text(space: Space, row: dict) -> str:
    """The front member's design file: the candidate designed (its notch table) and named."""
    from cppr_fab.app.design_file import dumps, parse_design
    from cppr_fab.model.design import resolve

    design = candidate_design(space.base, values_of(space, row), name=row["name"])
    if "segments" in design:
        from cppr_fab.app.robot_file import dumps_robot, parse_robot
        from cppr_fab.model.robot import resolve_robot

        return dumps_robot(resolve_robot(parse_robot(design)))
    return dumps(resolve(parse_design(design)).design)


def _figure(path: Path, space: Space, summary, front: list[dict]) -> bool:
    """Pairwise scatter of the objectives (one objective: against the candidate index)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    objs = [o.path for o in space.objectives]
    values, index = summary.points()
    if not len(index):
        return False
    pairs = [(a, b) for i, a in enumerate(objs) for b in objs[i + 1:]] or [("index", objs[0])]
    cols = min(3, len(pairs))
    rows_n = -(-len(pairs) // cols)
    fig, axes = plt.subplots(rows_n, cols, figsize=(4.2 * cols, 3.6 * rows_n), squeeze=False)

    def all_of(p):
        return index if p == "index" else values[:, objs.index(p)]

    def val(r, p):
        return r["index"] if p == "index" else r[f"obj.{p}"]

    for ax, (a, b) in zip(axes.flat, pairs):
        ax.scatter(all_of(a), all_of(b), s=8, c="0.7", label="feasible")
        ax.scatter([val(r, a) for r in front], [val(r, b) for r in front], s=18, c="tab:red", label="Pareto front")
        ax.set_xlabel(a if a == "index" else f"{a} [{OBJECTIVES[a][0]}]", fontsize=8)
        ax.set_ylabel(f"{b} [{OBJECTIVES[b][0]}]", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(pairs):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(f"{space.name}: {len(index)} feasible candidates, {len(front)} on the front", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110, metadata={"Software": None})  # no version stamp: same rows, same bytes
    plt.close(fig)
    return True


def _table(space: Space, front: list[dict], top: int) -> list[str]:
    heads = ["name", *(f"`{v.path}`" for v in space.variables), *(f"`{o.path}` ({o.goal})" for o in space.objectives),
             "status"]
    lines = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    for r in front[:top]:
        var = []
        for v in space.variables:
            if v.path.split(".")[-1] == "tubes":
                var.append(f"{r[f'var.{v.path}.outer.od']:g}×{r[f'var.{v.path}.outer.wall']:g} / "
                           f"{r[f'var.{v.path}.inner.od']:g}×{r[f'var.{v.path}.inner.wall']:g}")
            else:
                var.append(f"{r[f'var.{v.path}']:.6g}")
        obj = [f"{r[f'obj.{o.path}']:.6g}" for o in space.objectives]
        lines.append(f"| [{r['name']}](pareto/{r['name']}.json) | " + " | ".join(var + obj) + f" | {r['status']} |")
    return lines


def _feasibility(summary) -> list[str]:
    """The infeasible candidates counted: in all, by failed check code, by broken constraint (among
    the designed candidates; one may count under several codes and constraints), and those that could
    not be designed."""
    bad = summary.rows - summary.feasible
    undesigned = summary.rows - summary.designed
    parts = [f"check {c} fails × {k}" for c, k in sorted(summary.bad_codes.items())]
    parts += [f"`{c}` broken × {k}" for c, k in sorted(summary.by_con.items())]
    if undesigned:
        parts.append(f"not designable (infeasible or invalid) × {undesigned}")
    head = f"Feasible (every check passes or warns, every constraint holds): {summary.feasible} of {summary.rows}"
    return [head + (f"; infeasible {bad}: " + ", ".join(parts) if bad else "") + ".", ""]


def write_outputs(out: Path, space: Space, rows, evaluated: int, elapsed_s: float) -> str:
    """Write the Pareto designs, the figure and explore.md from the run's rows (a
    :class:`~cppr_fab.app.explore_summary.Summary` of them, or a list); the one-line summary."""
    from cppr_fab.app.explore_summary import Summary
    from cppr_fab.app.output import write_file_atomic

    if not isinstance(rows, Summary):
        summary = Summary(space, len(rows))
        for place, r in enumerate(rows):
            summary.add(place, r)
    else:
        summary = rows
    front = summary.front()
    pareto = out / "pareto"
    pareto.mkdir(parents=True, exist_ok=True)
    names = {r["name"] for r in front}
    for old in pareto.glob("*.json"):  # a resumed run's front replaces the earlier one
        if old.stem not in names:
            old.unlink()
    for r in front:
        write_file_atomic(pareto / f"{r['name']}.json", pareto_design_text(space, r).encode("utf-8"))
    drawn = _figure(out / "fig_pareto.png", space, summary, front)
    status, codes = summary.status, summary.codes
    counts = ", ".join(f"{status[s]} {s}" for s in ("pass", "warn", "fail", "infeasible", "invalid") if status[s])
    md = [f"# Design-space exploration: {space.name}", "",
          f"{summary.rows} candidates ({counts}); {evaluated} evaluated in this run in {elapsed_s:.1f} s, "
          f"the others read from results.parquet. Sampler: `{space.sampler['type']}`"
          + (f", seed {space.sampler['seed']}" if space.sampler["type"] != "grid" else "") + ".", "",
          "Objectives: " + ", ".join(f"`{o.path}` ({o.goal}, {OBJECTIVES[o.path][0]}: {OBJECTIVES[o.path][1]})"
                                     for o in space.objectives) + ".", ""]
    if space.constraints:
        md += ["Constraints: " + ", ".join(f"`{c.describe()}` ({OBJECTIVES[c.path][0]})" for c in space.constraints)
               + ".", ""]
    if codes:
        md += ["Failed checks among the candidates: " + ", ".join(f"{c} × {k}" for c, k in sorted(codes.items())) + ".",
               ""]
    md += _feasibility(summary)
    if drawn:
        md += ["![Pareto front](fig_pareto.png)", ""]
    md += [f"## The front: {len(front)} non-dominated candidates (top {min(space.top, len(front))})", "",
           "Each is a complete design file in pareto/ (`cppr-fab build pareto/<name>.json`).", "",
           *_table(space, front, space.top), ""]
    write_file_atomic(out / "explore.md", "\n".join(md).encode("utf-8"))
    return f"explore: {counts}; {summary.feasible} feasible; {len(front)} on the Pareto front; {evaluated} evaluated in {elapsed_s:.1f} s"
