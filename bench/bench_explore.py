"""Throughput of ``cppr-fab explore`` on this machine (issue 22's numbers): one candidate in process
(wall and CPU, with and without the costly objectives), the scheduling overhead per batch size, one
worker against two, and the whole command on N candidates on the default local cluster: wall, CPU
of the command and its workers, and their memory. Prints the load average first: other work on
the machine changes every number (say so when quoting them).

    PYTHONPATH=. python bench/bench_explore.py [--candidates 10000] [--batches 1,2,4,8,16,32] [--speedup 640]
        [--command-speedup 1000] [--skip-costly]

One worker against two (``--speedup N`` candidates) is the engine's steady state: every worker
warmed first with a batch pinned to it, then the CPU seconds of the command and of each worker
while timed are printed beside the rates, so a ratio below 2 shows where the other time went.
``--command-speedup N`` also times whole commands with ``--workers 1`` and ``--workers 2``, each
less its 16-candidate fixed part (interpreter, imports, cluster start and close, outputs).

``--candidates N`` sizes the command's run (the issue's 10 000 by default; fewer for a quick
measurement on a loaded machine: the time for 10 000 is then extrapolated and labelled so).

The candidates: Table I's notch table (a laser-cut flat table: the C609 radial-wall check runs) with
c and the base length varied, objectives reach and area (no costly objective). Scheduling overhead
for a batch size b: the round trip of a task that evaluates nothing, on a one-worker cluster, as a
share of b candidates' evaluation; and for the command: its CPU (command + workers) over N in-process
candidates' CPU, minus 1 (start-up, serialisation and scheduling together).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(ROOT))


def _space(count: int, objectives=("workspace.reach_mm", "workspace.area_mm2")) -> dict:
    return {"name": "bench", "base": json.loads((ROOT / "templates" / "table1_nitinol.json").read_text()),
            "variables": {"notches.c": {"range": [3.0, 3.5]}, "base_length": {"range": [6.0, 14.0]}},
            "sampler": {"type": "sobol", "count": count, "seed": 0},
            "objectives": [{"path": p} for p in objectives]}


def _load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} / {five:.2f} / {fifteen:.2f} (1/5/15 min)"


def _in_process(space, count: int | None = None) -> tuple[float, float]:
    """(wall s, CPU s) per candidate, evaluated here (imports and caches warmed first)."""
    from cppr_fab.app.explore_eval import evaluate, groups
    from cppr_fab.app.explore_samplers import candidates

    cands = candidates(space)[:count]
    costly = groups(o.path for o in space.objectives)
    evaluate(space.base, cands[0], space.region, space.workspace_samples, costly)
    t, c = time.perf_counter(), time.process_time()
    for v in cands:
        evaluate(space.base, v, space.region, space.workspace_samples, costly)
    return (time.perf_counter() - t) / len(cands), (time.process_time() - c) / len(cands)


def _cluster(workers: int):
    """(ExitStack, client) of a local cluster started as the command starts it (app.dask_engine)."""
    from cppr_fab.app.dask_engine import open_client

    return open_client(None, workers)


def _throughput(space, workers: int, batch: int) -> tuple[float, dict[str, float]]:
    """Candidates per second through the command's engine in steady state, and the CPU seconds each
    process spent while timed ({"command": ..., "worker 1": ..., ...}). Every worker is warmed
    before timing with a batch of its own (pinned to it: the scheduler would otherwise be free to
    give both warm-up batches to one worker, and the other would pay its lazy imports and first-call
    caches inside the timed run)."""
    import psutil

    from cppr_fab.app.explore_cli import _Dask, batch_size
    from cppr_fab.app.explore_eval import evaluate_batch
    from cppr_fab.app.explore_samplers import candidates

    cands = list(enumerate(candidates(space)))
    batch = batch_size(batch, len(cands), workers)  # as the command cuts them
    batches = [cands[k:k + batch] for k in range(0, len(cands), batch)]
    cluster, client = _cluster(workers)
    with cluster:
        client.run(lambda: __import__("cppr_fab.app.explore_eval"))  # the workers' imports, before timing
        addresses = sorted(client.scheduler_info()["workers"])
        client.gather([client.submit(evaluate_batch, space.base, cands[:batch], space.region,
                                     space.workspace_samples, pure=False, workers=[w], allow_other_workers=False)
                       for w in addresses])
        me = psutil.Process()
        procs = {"command": me, **{f"worker {k + 1}": psutil.Process(pid) for k, pid in
                                   enumerate(sorted(client.run(os.getpid).values()))}}
        cpu0 = {k: sum(p.cpu_times()[:2]) for k, p in procs.items()}
        t = time.perf_counter()
        n = sum(len(r) for r in _Dask(client, 4 * workers).run(evaluate_batch, batches, space.base, space.region,
                                                                space.workspace_samples))
        wall = time.perf_counter() - t
        cpu = {k: sum(p.cpu_times()[:2]) - cpu0[k] for k, p in procs.items()}
        assert n == len(cands)
        return n / wall, cpu


_LOOP = """
import os, sys, time
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, sys.argv[1]); sys.path.insert(0, os.path.join(sys.argv[1], "bench"))
import bench_explore as be
from cppr_fab.app.space_file import parse_space
space = parse_space(be._space(int(sys.argv[2])))
be._in_process(space, 2)  # imports and caches
sys.stdin.readline()  # start together
t = time.perf_counter()
be._in_process(space, int(sys.argv[2]))
print(time.perf_counter() - t)
"""


def _ceiling(count: int) -> float:
    """What two cores give this workload with no engine at all: the wall time of ``count`` in-process
    candidates in one process over that of two such processes started together, times 2. Shared
    caches and memory bandwidth (or two virtual CPUs on one physical core) put it below 2; no
    engine's two-worker speed-up can pass it."""
    def run(k: int) -> float:
        ps = [subprocess.Popen([sys.executable, "-c", _LOOP, str(ROOT), str(count)], stdin=subprocess.PIPE,
                               stdout=subprocess.PIPE, text=True) for _ in range(k)]
        time.sleep(8.0)  # every process past its imports before the go
        for p in ps:
            p.stdin.write("go\n")
            p.stdin.flush()
        return max(float(p.communicate()[0]) for p in ps)

    return 2 * run(1) / run(2)


def _noop_batch(base, batch, region, samples):
    """A task that evaluates nothing: its round trip is the scheduling cost alone."""
    return [{"index": i} for i, _ in batch]


def _round_trips(space, sizes: list[int], tasks: int = 100) -> dict[int, float]:
    """Seconds per task of :func:`_noop_batch` through the command's engine on one worker, per batch size."""
    from cppr_fab.app.explore_cli import _Dask
    from cppr_fab.app.explore_samplers import candidates

    cands = list(enumerate(candidates(space)))
    out = {}
    cluster, client = _cluster(1)
    with cluster:
        for b in sizes:
            c = (cands * (b // len(cands) + 1))[:b]
            client.submit(_noop_batch, space.base, c, None, 0).result()
            t = time.perf_counter()
            for _ in _Dask(client, 4).run(_noop_batch, [c] * tasks, space.base, None, 0):
                pass
            out[b] = (time.perf_counter() - t) / tasks
    return out


class _TreeMemory(threading.Thread):
    """Peak of the summed RSS of a process and all its descendants, sampled every 0.2 s (psutil)."""

    def __init__(self, pid: int):
        super().__init__(daemon=True)
        self.pid, self.peak, self.peak_one, self.stop = pid, 0, 0, threading.Event()

    def run(self) -> None:
        import psutil

        try:
            root = psutil.Process(self.pid)
        except psutil.NoSuchProcess:
            return
        while not self.stop.is_set():
            total = 0
            try:
                for p in [root, *root.children(recursive=True)]:
                    try:
                        rss = p.memory_info().rss
                    except psutil.NoSuchProcess:
                        continue
                    total += rss
                    self.peak_one = max(self.peak_one, rss)
            except psutil.NoSuchProcess:
                return
            self.peak = max(self.peak, total)
            self.stop.wait(0.2)


def _command(count: int, workers: int | None = None) -> dict:
    """The whole ``explore`` command on ``count`` candidates, default cluster: wall s, CPU s (the
    command, its workers and every other descendant, from the rusage of the waited-for), memory."""
    with tempfile.TemporaryDirectory(prefix="explore-bench-") as d:
        p = Path(d) / "space.json"
        p.write_text(json.dumps(_space(count)))
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-m", "cppr_fab", "explore", str(p), "-o", str(Path(d) / "o"),
                                 "-q", *(["--workers", str(workers)] if workers else [])], env={**os.environ, "PYTHONPATH": str(ROOT)}, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        mem = _TreeMemory(proc.pid)
        mem.start()
        out, err = proc.communicate()
        wall = time.perf_counter() - t
        mem.stop.set()
        mem.join()
        if proc.returncode:
            raise SystemExit(err)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        return {"wall": wall, "cpu": cpu, "tree_mb": mem.peak / 2**20, "one_mb": mem.peak_one / 2**20,
                "maxrss_mb": after.ru_maxrss / 1024}


def main() -> None:
    from cppr_fab.app.explore_cli import DEFAULT_BATCH
    from cppr_fab.app.space_file import parse_space

    ap = argparse.ArgumentParser()
    ap.add_argument("--candidates", type=int, default=10_000, help="candidates of the command's run (10 000)")
    ap.add_argument("--batches", default="1,2,4,8,16,32", help="batch sizes whose scheduling cost is measured")
    ap.add_argument("--speedup", type=int, default=640, help="candidates of the one- against two-worker runs")
    ap.add_argument("--command-speedup", type=int, default=0, help="also time whole commands of this many "
                    "candidates with --workers 1 and 2 (beyond their 16-candidate fixed part)")
    ap.add_argument("--skip-costly", action="store_true", help="skip the costly objectives' per-candidate cost")
    a = ap.parse_args()
    cores = os.cpu_count() or 1
    print(f"machine: {cores} cores, {_load()}: shared with other work, numbers are of this moment")

    space = parse_space(_space(64))
    per, per_cpu = _in_process(space)
    print(f"in process: {1000 * per:.1f} ms wall, {1000 * per_cpu:.1f} ms CPU per candidate (64 notch-table "
          "candidates, objectives reach and area)")
    if not a.skip_costly:
        for label, objs, k in (("+ workspace volumes", ["workspace.volume_mm3.voxel"], 16),
                               ("+ laser time", ["laser.beam_on_time_s"], 16),
                               ("+ tip stiffness", ["stiffness.tip_N_mm"], 16),
                               ("+ capacity", ["stiffness.capacity_N"], 2)):
            w, c = _in_process(parse_space(_space(k, ("workspace.reach_mm", *objs))), k)
            print(f"  {label:<20}: {1000 * w:8.1f} ms wall, {1000 * c:8.1f} ms CPU per candidate ({k} candidates; "
                  f"{c / per_cpu:.2f}x the plain CPU)")

    sizes = [int(b) for b in a.batches.split(",")]
    trips = _round_trips(space, sizes)
    print(f"scheduling cost per task (one worker, a task evaluating nothing), against b candidates' "
          f"{1000 * per_cpu:.1f} ms CPU each:")
    for b, rt in trips.items():
        print(f"  batch {b:>3}: {1000 * rt:6.1f} ms = {100 * rt / (b * per_cpu):5.1f} % of the evaluation")
    good = [b for b, rt in trips.items() if rt <= 0.05 * b * per_cpu]
    print(f"  smallest batch at <= 5 %: {min(good) if good else 'none measured'} (the command's default: "
          f"{DEFAULT_BATCH})")

    print(f"two in-process loops of {a.speedup // 2} candidates at once against one (no engine): "
          f"{_ceiling(a.speedup // 2):.2f}x (the ceiling this machine gives this workload; {_load()})")
    sp = parse_space(_space(max(a.speedup, 4)))
    t1, cpu1 = _throughput(sp, 1, DEFAULT_BATCH)
    print(f"{_load()}")
    t2, cpu2 = _throughput(sp, 2, DEFAULT_BATCH)
    print(f"batch <= {DEFAULT_BATCH}, {a.speedup} candidates, every worker warm: 1 worker {t1:.2f}/s, 2 workers "
          f"{t2:.2f}/s: speed-up {t2 / t1:.2f}x (target >= 1.7x; {_load()})")
    for label, cpu in (("1 worker", cpu1), ("2 workers", cpu2)):
        print(f"  CPU while timed, {label}: " + ", ".join(f"{k} {v:.2f} s" for k, v in cpu.items())
              + f"; {1000 * sum(cpu.values()) / a.speedup:.1f} ms per candidate in all")

    if a.command_speedup:
        rates = {}
        for w in (1, 2):
            fixed, run = _command(16, w), _command(a.command_speedup, w)
            beyond = run["wall"] - fixed["wall"]
            rates[w] = (a.command_speedup - 16) / beyond if beyond > 0.1 * run["wall"] else float("nan")
            print(f"  the command, --workers {w}, {a.command_speedup} candidates: {run['wall']:.1f} s wall "
                  f"(16 candidates: {fixed['wall']:.1f} s); beyond the fixed part {rates[w]:.1f} candidates/s")
        print("  the command's speed-up, two workers over one: " + (
            f"{rates[2] / rates[1]:.2f}x (target >= 1.7x; {_load()})" if rates[1] == rates[1] and rates[2] == rates[2]
            else "not measured: a run took less than its fixed part plus 10 % (give more candidates)"))

    n = a.candidates
    small = _command(16)  # the fixed part: interpreter, imports, cluster start and close, outputs
    _, before = _in_process(space)
    r = _command(n)
    _, after = _in_process(space)
    # this machine's speed drifts by tens of per cent within minutes: the in-process reference is the
    # mean of one taken just before the command and one just after (both printed)
    per_cpu = (before + after) / 2
    print(f"in-process reference around the command: {1000 * before:.1f} ms before, {1000 * after:.1f} ms after "
          "per candidate (CPU; their mean is the reference below)")
    over = r["cpu"] / (n * per_cpu) - 1
    print(f"the command, default cluster ({cores} workers), {n} candidates: {r['wall']:.1f} s wall "
          f"({n / r['wall']:.1f}/s), {r['cpu']:.1f} s CPU (command + workers); CPU over {n} in-process "
          f"candidates' {n * per_cpu:.1f} s: {100 * over:+.1f} % (start-up, serialisation, scheduling)")
    if n > 16:
        rate = (n - 16) / max(r["wall"] - small["wall"], 1e-9)
        marginal = (r["cpu"] - small["cpu"]) / ((n - 16) * per_cpu) - 1
        print(f"  16 candidates: {small['wall']:.1f} s wall, {small['cpu']:.1f} s CPU (the fixed part); beyond it "
              f"{rate:.1f} candidates/s and a CPU overhead of {100 * marginal:+.1f} % over the in-process evaluation")
        if n != 10_000:
            print(f"  10 000 candidates at these rates: ~{small['wall'] + (10_000 - 16) / rate:.0f} s "
                  "(extrapolated; target <= 180 s)")
    if n == 10_000:
        print(f"  target <= 180 s: {'met' if r['wall'] <= 180 else 'NOT met'}")
    print(f"  memory: peak {r['tree_mb']:.0f} MB summed over the command and its processes (largest one "
          f"{r['one_mb']:.0f} MB; target <= 1024 MB); {_load()}")
    print(f"bench's own peak RSS: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


if __name__ == "__main__":
    main()
