"""Throughput of ``cppr-fab explore``'s engine on this machine: one candidate in process, the
default local cluster with one and two workers, the scheduling overhead per batch size, and the
memory of the command. Prints the numbers and the load average (other work on the machine
changes them; say so when quoting them).

    PYTHONPATH=. python bench/bench_explore.py [--count 96] [--batches 1,4,16]

The candidates: Table I's notch table with c and the base length varied (no design method), and
the shipped templates/table1_space.json (target designs: the Section III method per candidate).
Scheduling overhead for a batch size b, two ways: wall time on a one-worker cluster (started and
warmed before timing) over the in-process time of the same candidates, minus 1 (one worker: no
parallel speed-up to hide it; noisy on a loaded machine), and the round trip of a task that
evaluates nothing, as a share of b candidates' evaluation time (steadier).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(ROOT))


def _space(count: int) -> dict:
    return {"name": "bench", "base": json.loads((ROOT / "templates" / "table1_nitinol.json").read_text()),
            "variables": {"notches.c": {"range": [3.0, 3.5]}, "base_length": {"range": [6.0, 14.0]}},
            "sampler": {"type": "sobol", "count": count, "seed": 0},
            "objectives": [{"path": "workspace.reach_mm"}, {"path": "workspace.area_mm2"}]}


def _in_process(space) -> float:
    from cppr_fab.app.explore_eval import evaluate
    from cppr_fab.app.explore_samplers import candidates

    cands = candidates(space)
    evaluate(space.base, cands[0], space.region, space.workspace_samples)  # imports and caches warm
    t = time.perf_counter()
    for c in cands:
        evaluate(space.base, c, space.region, space.workspace_samples)
    return (time.perf_counter() - t) / len(cands)


def _cluster_run(space, workers: int, batch: int) -> tuple[float, float]:
    """(seconds for the candidates once the cluster is up, cluster start-up seconds)."""
    from dask.distributed import Client, LocalCluster

    from cppr_fab.app.explore_cli import _Dask
    from cppr_fab.app.explore_eval import evaluate_batch
    from cppr_fab.app.explore_samplers import candidates

    cands = list(enumerate(candidates(space)))
    batches = [cands[k:k + batch] for k in range(0, len(cands), batch)]
    t0 = time.perf_counter()
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=50) as cluster, Client(cluster) as client:
        client.run(lambda: __import__("cppr_fab.app.explore_eval"))  # the workers' imports, before timing
        warm = [(0, cands[0][1])]
        client.submit(evaluate_batch, space.base, warm, space.region, space.workspace_samples).result()
        up = time.perf_counter() - t0
        t = time.perf_counter()
        n = sum(len(r) for r in _Dask(client, 4 * workers).run(evaluate_batch, batches, space.base, space.region,
                                                                space.workspace_samples))
        assert n == len(cands)
        return time.perf_counter() - t, up


def _noop_batch(base, batch, region, samples):
    """A task that evaluates nothing: its round trip is the scheduling cost alone."""
    return [{"index": i} for i, _ in batch]


def _round_trip(space, batch: int, tasks: int = 200) -> float:
    """Seconds per task of :func:`_noop_batch` through the command's engine on one worker."""
    from dask.distributed import Client, LocalCluster

    from cppr_fab.app.explore_cli import _Dask
    from cppr_fab.app.explore_samplers import candidates

    c = list(enumerate(candidates(space)))[:batch]
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=50) as cluster, Client(cluster) as client:
        client.submit(_noop_batch, space.base, c, None, 0).result()
        t = time.perf_counter()
        for _ in _Dask(client, 4).run(_noop_batch, [c] * tasks, space.base, None, 0):
            pass
        return (time.perf_counter() - t) / tasks


def _command_memory(space_path: Path) -> tuple[float, float]:
    """(wall s, peak RSS MB) of the whole command and its workers, from the children's rusage."""
    with tempfile.TemporaryDirectory(prefix="explore-bench-") as d:
        t = time.perf_counter()
        code = ("import resource, sys; from cppr_fab.app.cli import main; rc = main(sys.argv[1:]); "
                "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, "
                "resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); sys.exit(rc)")
        r = subprocess.run([sys.executable, "-c", code, "explore", str(space_path), "-o", d, "-q"],
                           capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
        wall = time.perf_counter() - t
        if r.returncode:
            raise SystemExit(r.stderr)
        self_kb, child_kb = map(int, r.stdout.split()[-2:])
        return wall, max(self_kb, child_kb) / 1024


def main() -> None:
    from cppr_fab.app.space_file import parse_space

    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=96)
    ap.add_argument("--batches", default="1,4,16")
    a = ap.parse_args()
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} / {os.getloadavg()[1]:.2f} "
          f"/ {os.getloadavg()[2]:.2f} (1/5/15 min): shared with other work, numbers are of this moment")
    space = parse_space(_space(a.count))
    per = _in_process(space)
    print(f"in process: {1000 * per:.1f} ms per notch-table candidate ({a.count} candidates)")
    table1 = parse_space(json.loads((ROOT / "templates" / "table1_space.json").read_text()))
    t1 = _in_process(parse_space({**json.loads((ROOT / "templates" / "table1_space.json").read_text()),
                                  "sampler": {"type": "sobol", "count": 8, "seed": 0}}))
    print(f"in process: {1000 * t1:.1f} ms per table1_space candidate (target design: the Section III method)")
    for b in map(int, a.batches.split(",")):
        wall, up = _cluster_run(space, 1, b)
        over = wall / (per * a.count) - 1
        print(f"1 worker, batch {b:>3}: {a.count / wall:6.1f} candidates/s, overhead {100 * over:+.1f} % of the "
              f"evaluation time (cluster start {up:.1f} s)")
    for b in map(int, a.batches.split(",")):
        rt = _round_trip(space, b)
        print(f"batch {b:>3}: a task's round trip without evaluation {1000 * rt:.1f} ms = "
              f"{100 * rt / (b * per):.1f} % of its {b} candidates' evaluation ({1000 * b * per:.0f} ms)")
    b = 4
    one, _ = _cluster_run(space, 1, b)
    two, _ = _cluster_run(space, 2, b)
    print(f"batch {b}: 1 worker {a.count / one:.1f}/s, 2 workers {a.count / two:.1f}/s: speed-up {one / two:.2f}x")
    with tempfile.TemporaryDirectory(prefix="explore-bench-") as d:
        p = Path(d) / "space.json"
        p.write_text(json.dumps(_space(a.count)))
        wall, mb = _command_memory(p)
    print(f"the command (default cluster, {a.count} candidates): {wall:.1f} s wall, peak RSS {mb:.0f} MB "
          "(largest of the command and its worker processes)")
    print(f"table1_space: {len(table1.variables)} variables, {table1.sampler['count']} candidates; at "
          f"{1000 * t1:.0f} ms each ≈ {table1.sampler['count'] * t1 / max(os.cpu_count() or 1, 1):.0f} s on all cores")
    print(f"own peak RSS: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


if __name__ == "__main__":
    main()
