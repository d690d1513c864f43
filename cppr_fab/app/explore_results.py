"""DIR/results.parquet of ``cppr-fab explore``: rows as columns, written in part files as they
arrive, read back for ``--resume`` and the Pareto front (docs/explore.md).

``results.parquet`` is a folder of part files (``part-000001.parquet`` …; pyarrow reads the folder
as one table). Each part is written beside its final name and renamed into place, so a killed run
leaves only whole parts: the rows it finished, no torn file.

Columns: ``index`` (the candidate's place in the sampler's sequence), ``hash`` (SHA-256 of its
design file without the name), ``name``, ``var.<path>`` per variable (the tube pair as
``var.tubes`` = its choice index plus ``var.tubes.outer.od`` … in mm), ``obj.<path>`` per
objective (null where it does not apply or the candidate could not be designed), ``status``,
``failed`` and ``warned`` (check codes), ``problem`` (why an invalid/infeasible design is one),
``con.<path>`` per constraint (whether the value ``obj.<path>`` keeps its bounds) and ``feasible``
(every check passes or warns and every constraint holds: :func:`feasible`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from cppr_fab.app.explore_eval import OBJECTIVES
from cppr_fab.app.space_file import Space

_TUBE_COLUMNS = ("outer.od", "outer.wall", "inner.od", "inner.wall")


def arrow_schema(space: Space):
    """The fixed column types: every part file of a space has the same schema."""
    import pyarrow as pa

    fields = [pa.field("index", pa.int64()), pa.field("hash", pa.string()), pa.field("name", pa.string())]
    for v in space.variables:
        if v.path.split(".")[-1] == "tubes":
            fields.append(pa.field(f"var.{v.path}", pa.int64()))
            fields += [pa.field(f"var.{v.path}.{c}", pa.float64()) for c in _TUBE_COLUMNS]
        else:
            fields.append(pa.field(f"var.{v.path}", pa.int64() if v.path.endswith("target.n") else pa.float64()))
    fields += [pa.field(f"obj.{p}", pa.float64()) for p in OBJECTIVES]
    fields += [pa.field("status", pa.string()), pa.field("failed", pa.list_(pa.string())),
               pa.field("warned", pa.list_(pa.string())), pa.field("problem", pa.string())]
    fields += [pa.field(f"con.{c.path}", pa.bool_()) for c in space.constraints]
    fields.append(pa.field("feasible", pa.bool_()))
    return pa.schema(fields)


def passes_checks(row: dict) -> bool:
    """Designed, and no check fails (status pass or warn)."""
    return row["status"] in ("pass", "warn")


def broken(space: Space, row: dict) -> list:
    """The constraints a parquet row does not keep (its ``obj.<path>`` values against the bounds)."""
    return [c for c in space.constraints if not c.holds(row.get(f"obj.{c.path}"))]


def feasible(space: Space, row: dict) -> bool:
    """A parquet row's verdict: every check passes or warns, and every constraint holds. Computed from
    the row's own status and values, so a row read back (``--resume``) is judged as a new one."""
    return passes_checks(row) and not broken(space, row)


def variable_columns(space: Space, values: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for v in space.variables:
        x = values[v.path]
        if v.path.split(".")[-1] == "tubes":
            out[f"var.{v.path}"] = v.choices.index(x)
            for c in _TUBE_COLUMNS:
                which, key = c.split(".")
                out[f"var.{v.path}.{c}"] = float(x[which][key])
        else:
            out[f"var.{v.path}"] = x
    return out


def values_of(space: Space, row: dict) -> dict[str, Any]:
    """The candidate a row stands for (inverse of :func:`variable_columns`)."""
    out = {}
    for v in space.variables:
        if v.path.split(".")[-1] == "tubes":
            out[v.path] = v.choices[int(row[f"var.{v.path}"])]
        else:
            out[v.path] = row[f"var.{v.path}"]
    return out


def flat_row(space: Space, values: dict[str, Any], row: dict) -> dict[str, Any]:
    """One parquet row from a candidate and its :func:`~cppr_fab.app.explore_eval.evaluate` row."""
    flat = {"index": row["index"], "hash": row["hash"], "name": f"{space.name}-{row['hash'][:12]}",
            **variable_columns(space, values), **{f"obj.{p}": row["objectives"].get(p) for p in OBJECTIVES},
            "status": row["status"], "failed": list(row["failed"]), "warned": list(row["warned"]),
            "problem": row["problem"]}
    for c in space.constraints:
        flat[f"con.{c.path}"] = c.holds(flat[f"obj.{c.path}"])
    flat["feasible"] = feasible(space, flat)
    return flat


class PartWriter:
    """Appends rows to ``folder`` (results.parquet/) as numbered part files, each renamed into place."""

    def __init__(self, folder: Path, space: Space):
        self.folder, self.schema = folder, arrow_schema(space)
        folder.mkdir(parents=True, exist_ok=True)
        taken = [int(p.stem.split("-")[1]) for p in folder.glob("part-*.parquet")]
        self.next = max(taken, default=0) + 1
        self.rows_written = 0

    def write(self, rows: list[dict]) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        if not rows:
            return
        table = pa.Table.from_pylist(rows, schema=self.schema)
        final = self.folder / f"part-{self.next:06d}.parquet"
        tmp = self.folder / f".{final.name}.tmp"
        pq.write_table(table, tmp)
        os.replace(tmp, final)
        self.next += 1
        self.rows_written += len(rows)


def read_rows(folder: Path) -> list[dict]:
    """Every row of the part files in ``folder`` (no folder: none)."""
    import pyarrow.parquet as pq

    parts = sorted(folder.glob("part-*.parquet")) if folder.is_dir() else []
    rows = []
    for p in parts:
        rows += pq.read_table(p).to_pylist()
    return rows


def iter_row_batches(folder: Path, batch_rows: int = 4096):
    """The rows of :func:`read_rows` a batch (a list of at most ``batch_rows`` dicts) at a time."""
    import pyarrow.parquet as pq

    for p in sorted(folder.glob("part-*.parquet")) if folder.is_dir() else []:
        for b in pq.ParquetFile(p).iter_batches(batch_size=batch_rows):
            yield b.to_pylist()


def _dominates(a: list[float], b: list[float]) -> bool:
    return all(x >= y for x, y in zip(a, b)) and any(x > y for x, y in zip(a, b))


def pareto_front(space: Space, rows: list[dict]) -> list[dict]:
    """The non-dominated rows among the feasible ones (every check passes or warns, every constraint
    holds: :func:`feasible`) with every objective, each objective turned to "larger is better"; in
    order of the first objective's goal, then hash. Equal objective vectors: the lowest hash stands
    for them."""
    signs = [1.0 if o.goal == "max" else -1.0 for o in space.objectives]
    ok = [r for r in rows if feasible(space, r)
          and all(r[f"obj.{o.path}"] is not None for o in space.objectives)]
    vecs = [[s * r[f"obj.{o.path}"] for s, o in zip(signs, space.objectives)] for r in ok]
    # in descending lexicographic order a dominating vector always comes first, and whatever
    # dominates a vector is itself dominated by, or is, a front member: comparing with the front suffices
    front, kept = [], []
    for r, v in sorted(zip(ok, vecs), key=lambda t: (tuple(-x for x in t[1]), t[0]["hash"])):
        if any(w == v or _dominates(w, v) for w in kept):
            continue
        kept.append(v)
        front.append(r)
    return front
