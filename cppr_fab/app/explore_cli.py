"""``cppr-fab explore SPACE.json -o DIR``: a design-space search on Dask (docs/explore.md).

The candidates of the space's sampler are evaluated in batches (:func:`explore_eval.evaluate_batch`:
design, checks, objectives; no files) on ``dask.distributed``: by default a ``LocalCluster`` of
worker processes (one per core, one thread each) that the command starts and closes; with
``--scheduler tcp://HOST:PORT`` a running cluster; with ``--workers 0`` in this process, no Dask.
Rows stream into DIR/results.parquet as batches finish (:mod:`explore_results`), at most
:data:`FLUSH_ROWS` rows or :data:`FLUSH_SECONDS` after they arrived; ``--resume`` skips candidates
whose design hash is already there. A grid, Sobol or LHS run holds no row per candidate
(:func:`_stream`, :mod:`explore_summary`): its memory does not grow with the count beyond compact
arrays (docs/benchmarks.md). At the end: DIR/pareto/*.json and DIR/explore.md
(:mod:`explore_report`). Dask, pyarrow and Optuna (the extra ``explore``) are imported only here.
"""

from __future__ import annotations

import sys
import time
from contextlib import closing
from pathlib import Path
from typing import Iterator

from cppr_fab.app.cli_common import Progress
from cppr_fab.app.exits import EXIT_BAD_INPUT, EXIT_OK

#: most candidates per Dask task, by measurement (bench/bench_explore.py, docs/benchmarks.md): a task's
#: bare round trip was 24-36 ms on the loaded 2-core machine (load 5-7) against 27 ms CPU per notch-table
#: candidate (0.3 s for a target design), 16 % of an 8-candidate task; 32 keeps it near 4 % while a lost
#: worker or the run's tail costs at most 32 candidates' time. A run of few candidates is cut into at
#: least two tasks per worker thread (:func:`batch_size`), so that every worker has work.
DEFAULT_BATCH = 32
FLUSH_ROWS, FLUSH_SECONDS = 64, 2.0


def add_explore_parser(sub) -> None:
    e = sub.add_parser("explore", help="search a design space (SPACE.json) on Dask; extra 'explore'",
                       description="Evaluate the candidates of a design space (design, checks, objectives; no files) "
                       "on a Dask cluster, stream them to DIR/results.parquet, and write the Pareto front as "
                       "design files DIR/pareto/*.json and DIR/explore.md. Needs pip install -e '.[explore]'.")
    e.add_argument("space", type=Path, help="SPACE.json (docs/explore.md)")
    e.add_argument("-o", "--out", type=Path, required=True, help="output folder")
    e.add_argument("--scheduler", help="address of a running Dask scheduler, e.g. tcp://10.0.0.5:8786")
    e.add_argument("--workers", type=int, help="local worker processes (default: one per core; 0: evaluate in "
                   "this process without Dask)")
    e.add_argument("--resume", action="store_true", help="continue DIR/results.parquet: skip candidates already in it")
    e.add_argument("--batch", type=int, default=DEFAULT_BATCH, help=f"most candidates per task (default {DEFAULT_BATCH}; "
                   "fewer when the run has fewer than two tasks' worth per worker)")
    e.add_argument("-q", "--quiet", action="store_true", help="no progress or summary on stderr")


def _fail(message: str) -> int:
    print(f"cppr-fab: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _missing_extra() -> str | None:
    from cppr_fab.app.dask_engine import missing_extra

    return missing_extra("explore", ("dask.distributed", "optuna", "pyarrow"))


def batch_size(most: int, todo: int, threads: int) -> int:
    """Candidates per task: at most ``most``, and small enough for two tasks per worker thread."""
    return max(1, min(most, -(-todo // (2 * threads))))


class _Serial:
    """The engine with no Dask: each batch evaluated here, in order."""

    threads = 1

    def run(self, fn, batches, *args) -> Iterator[list[dict]]:
        for b in batches:
            yield fn(*args[:1], b, *args[1:])


class _Dask:
    """Batches as Dask tasks on a client, at most ``window`` in flight, yielded as they finish."""

    def __init__(self, client, window: int, threads: int = 1):
        self.client, self.window, self.threads = client, window, threads

    def run(self, fn, batches, *args) -> Iterator[list[dict]]:
        from dask.distributed import as_completed

        base, rest = args[0], args[1:]
        base_f = self.client.scatter(base, broadcast=True)
        todo = iter(batches)
        ac = as_completed()
        for b in todo:
            ac.add(self.client.submit(fn, base_f, b, *rest, pure=False))
            if ac.count() >= self.window:
                break
        for fut in ac:
            rows = fut.result()
            fut.release()
            nxt = next(todo, None)
            if nxt is not None:
                ac.add(self.client.submit(fn, base_f, nxt, *rest, pure=False))
            yield rows


def cmd_explore(args) -> int:
    from cppr_fab.app.space_file import load_space

    from cppr_fab.app import dask_engine as engine

    problem = engine.workers_problem(args.workers, args.scheduler)
    if problem:
        return _fail(problem)
    if not 1 <= args.batch <= 1000:
        return _fail(f"--batch: expected 1 ... 1000 candidates per task, got {args.batch}")
    space = load_space(args.space)  # a SpaceError exits 2 naming the field
    missing = _missing_extra()
    if missing:
        return _fail(missing)
    results = args.out / "results.parquet"
    if results.exists() and not args.resume:
        return _fail(f"{results} already holds results: --resume to continue it, or another -o")
    if args.out.exists() and not args.out.is_dir():
        return _fail(f"-o {args.out}: exists and is not a folder")
    from cppr_fab.app.exits import snapshot

    args.target, args.before = results, snapshot(results)  # an interrupt says whether rows were kept
    if args.workers == 0:
        return _explore(args, space, _Serial())
    try:
        stack, client = engine.open_client(args.scheduler, args.workers)
    except ConnectionError as e:
        return _fail(str(e))
    with stack:
        threads = sum(client.nthreads().values()) or 1
        try:
            return _explore(args, space, _Dask(client, window=4 * threads, threads=threads))
        except Exception as e:  # the cluster's own failures (every worker lost, a batch killed its workers)
            if not engine.is_cluster_failure(e):
                raise
            return _fail(f"the Dask cluster failed ({type(e).__name__}: {e}); the rows finished so far are in "
                         f"{args.out / 'results.parquet'} (--resume continues)")


def _explore(args, space, engine) -> int:
    from cppr_fab.app import explore_samplers as samplers
    from cppr_fab.app.explore_eval import candidate_design, design_hash
    from cppr_fab.app.explore_report import write_outputs
    from cppr_fab.app.explore_results import PartWriter, read_rows

    folder = args.out / "results.parquet"
    # what the outputs read of a row (the front, the figure, the table, the counts): about a third of
    # the written row, kept for every trial of an NSGA-II run (at most ``trials``); the other samplers
    # stream (:func:`_stream`)
    paths = [*(o.path for o in space.objectives), *(c.path for c in space.constraints)]
    needed = {"index", "hash", "name", "status", "failed", "feasible", *(f"obj.{p}" for p in paths),
              *(f"con.{c.path}" for c in space.constraints)}
    kept = lambda r: {k: v for k, v in r.items() if k in needed or k.startswith("var.")}  # noqa: E731
    nsga2 = space.sampler["type"] == "nsga2"
    known = {r["hash"]: kept(r) for r in read_rows(folder)} if args.resume and nsga2 else {}
    writer = PartWriter(folder, space)
    from cppr_fab.app.explore_eval import groups

    extra = (space.region, space.workspace_samples, groups(paths))  # a constraint's costly group too

    def evaluate_all(cands: list[tuple[int, dict]], progress: Progress) -> dict[str, dict]:
        """Rows by hash of ``cands`` (index, values): known ones read, the rest evaluated and written."""
        out, todo = {}, []
        for i, values in cands:
            h = design_hash(candidate_design(space.base, values))
            if h in known:
                out[h] = known[h]
            elif h not in out:  # a repeated candidate (Optuna may ask one twice) is evaluated once
                todo.append((i, values))
                out[h] = None
        progress.count(len(cands) - len(todo), "candidates")
        by_index = dict(todo)
        size = batch_size(args.batch, len(todo), engine.threads)
        batches = [todo[k:k + size] for k in range(0, len(todo), size)]
        with closing(_evaluated(engine, batches, space, extra, writer, progress, by_index.__getitem__)) as done:
            for r, flat in done:
                out[r["hash"]] = known[r["hash"]] = kept(flat)
        return out

    t0 = time.monotonic()
    if nsga2:
        study = samplers.nsga2_study(space)
        total = space.sampler["trials"]
        progress, rows = Progress(args.quiet, total), {}
        while len(study.trials) < total:
            base_i = len(study.trials)
            asked = [samplers.ask(study, space) for _ in range(min(space.sampler["population"], total - base_i))]
            got = evaluate_all([(base_i + k, v) for k, (_, v) in enumerate(asked)], progress)
            for (trial, values) in asked:
                r = got[design_hash(candidate_design(space.base, values))]
                samplers.tell(study, space, trial, _eval_view(space, r))
                rows[r["hash"]] = r
        rows = list(rows.values())
    else:
        progress = Progress(args.quiet, samplers.count(space))
        rows = _stream(args, space, engine, writer, extra, progress)
    progress.close()
    elapsed = time.monotonic() - t0
    summary = write_outputs(args.out, space, rows, writer.rows_written, elapsed)
    if not args.quiet:
        print(summary, file=sys.stderr)
    print(f"wrote {args.out}")
    return EXIT_OK


def _stream(args, space, engine, writer, extra, progress):
    """A grid, sobol or lhs run in memory bounded by the candidate count's compact arrays (~105 bytes
    a candidate at the peak while rows stream, docs/benchmarks.md): the candidates generated lazily, the 32-byte digests of
    their designs in one array for ``--resume`` and repeats, the rows counted into a
    :class:`~cppr_fab.app.explore_summary.Summary` as they arrive or are read back; a row's values
    held only while its batch is in flight. The same rows, files and order as a list of every row."""
    import numpy as np

    from cppr_fab.app import explore_samplers as samplers
    from cppr_fab.app.explore_eval import candidate_digest
    from cppr_fab.app.explore_results import iter_row_batches
    from cppr_fab.app.explore_summary import Summary

    n = samplers.count(space)
    digests = np.empty(n, "S32")  # numpy compares fixed-width bytes as wholes: a digest's trailing NULs too
    for i, values in enumerate(samplers.iter_candidates(space)):
        digests[i] = candidate_digest(space.base, values)
    uniq, first = np.unique(digests, return_index=True)  # a repeated design is the place it first took
    del digests
    fresh = np.zeros(n, bool)
    fresh[first] = True
    summary = Summary(space, n)
    if args.resume:
        for batch in iter_row_batches(args.out / "results.parquet"):
            got = np.array([bytes.fromhex(r["hash"]) for r in batch], "S32")
            pos = np.minimum(np.searchsorted(uniq, got), len(uniq) - 1)
            for r, p, hit in zip(batch, pos, uniq[pos] == got):
                if hit and fresh[first[p]]:  # a candidate of this space, not yet counted
                    fresh[first[p]] = False
                    summary.add(int(first[p]), r)
    del uniq, first
    todo = int(fresh.sum())
    progress.count(n - todo, "candidates")  # read back or repeated
    size = batch_size(args.batch, todo, engine.threads)
    pending: dict[int, dict] = {}  # values of the candidates in flight, by place

    def batches():
        b = []
        for i, values in enumerate(samplers.iter_candidates(space)):
            if fresh[i]:
                b.append((i, values))
                if len(b) == size:
                    pending.update(b)
                    yield b
                    b = []
        if b:
            pending.update(b)
            yield b

    with closing(_evaluated(engine, batches(), space, extra, writer, progress, pending.pop)) as done:
        for r, flat in done:
            summary.add(r["index"], flat)
    return summary


def _evaluated(engine, batches, space, extra, writer, progress, values_of):
    """Each evaluated row of ``batches`` on ``engine`` as (row, flat row), the flat rows streamed to
    ``writer`` as they arrive (every FLUSH_ROWS rows or FLUSH_SECONDS) and what arrived written also
    when interrupted (the callers close it with ``contextlib.closing``, so that happens as soon as
    they stop, not when the generator is collected); ``values_of(index)`` gives a candidate's
    variables."""
    from cppr_fab.app.explore_eval import evaluate_batch
    from cppr_fab.app.explore_results import flat_row

    buffer, last = [], time.monotonic()
    try:
        for rows in engine.run(evaluate_batch, batches, space.base, *extra):
            for r in rows:
                flat = flat_row(space, values_of(r["index"]), r)
                buffer.append(flat)
                yield r, flat
            progress.count(len(rows), "candidates")
            if len(buffer) >= FLUSH_ROWS or time.monotonic() - last >= FLUSH_SECONDS:
                writer.write(buffer)
                buffer, last = [], time.monotonic()
    finally:  # also when interrupted: what arrived is kept
        writer.write(buffer)


def _eval_view(space, flat: dict) -> dict:
    """A parquet row seen as :func:`evaluate`'s row (objectives by path), for Optuna's ``tell``."""
    from cppr_fab.app.explore_eval import OBJECTIVES

    return {"objectives": {p: flat.get(f"obj.{p}") for p in OBJECTIVES}, "failed": flat["failed"]}
