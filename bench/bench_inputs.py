"""Speed and memory of the bulk input files: ``compare`` CSVs and ``simulate --joints`` batches.

Run: ``python bench/bench_inputs.py [--rows 100000] [--sets 1000000]``

* compare (issue 19 item 5; budget 10⁵ rows ≤ 2 s, ≤ 200 MB): a measurement of Table I at
  10⁵ / 11 actuations (every notch base and the tip) read and compared with the model
  (:func:`compare.compare`), then the whole ``cppr-fab compare`` command (figure and compare.json
  included);
* simulate --joints (issue 19 item 6; budget 10⁶ sets ≤ 15 s, ≤ 1 GB): 10⁶ random joint sets of
  the two-segment template within its ranges, as CSV and as .npy, through the whole command
  (imports, the robot's design, reading, evaluation, its CSV output written to a file), and the
  CSV case split into read, evaluate and write.

Each measurement runs in a fresh child process (this script with ``--child``) so its peak resident
memory (``resource.getrusage``) is its own; the child's Python allocation peak (``tracemalloc``,
a separate run, as tracing slows the code) is printed beside it. Wall time is printed with the
process's CPU time and the load average: on a shared machine wall time grows with the load, CPU
time much less.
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

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
TABLE1 = REPO / "templates" / "table1_nitinol.json"
SEC5 = REPO / "templates" / "sec5_two_segment_nitinol.json"
COMPARE_BUDGET = (2.0, 200.0)  # s, MB
JOINTS_BUDGET = (15.0, 1024.0)


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # kB on Linux


def child(kind: str, args: list[str], trace: bool) -> None:
    """One measurement; prints a JSON line of its numbers on stdout."""
    import tracemalloc

    t0, c0 = time.perf_counter(), _cpu()
    out: dict = {}
    if kind == "cli":
        from cppr_fab.app.cli import main

        if trace:
            tracemalloc.start()
        real = sys.stdout
        target = os.environ.get("BENCH_STDOUT", os.devnull)
        with open(target, "w") as sink:
            sys.stdout = sink
            try:
                out["exit"] = main(args)
            finally:
                sys.stdout = real
    elif kind == "compare":
        from cppr_fab.app.compare import compare
        from cppr_fab.app.robot_file import load_robot
        from cppr_fab.model.design import resolve

        resolved = resolve(load_robot(TABLE1).segments[0].design)
        out["baseline_rss_mb"] = _rss_mb()
        if trace:
            tracemalloc.start()
        t0, c0 = time.perf_counter(), _cpu()
        res = compare(resolved, Path(args[0]))
        out["actuations"] = len(res["results"])
    elif kind == "joints":
        import io

        from cppr_fab.app import joint_batch, robot_cli
        from cppr_fab.app.robot_file import load_robot
        from cppr_fab.model.robot import resolve_robot

        rr = resolve_robot(load_robot(SEC5))
        out["baseline_rss_mb"] = _rss_mb()
        if trace:
            tracemalloc.start()
        t0, c0 = time.perf_counter(), _cpu()
        sets = robot_cli.read_checked_joints(rr, Path(args[0]))
        t1 = time.perf_counter()
        batch = joint_batch.evaluate(rr, sets)
        t2 = time.perf_counter()
        sink = io.StringIO()
        joint_batch.write_csv(batch, sink)
        t3 = time.perf_counter()
        out.update(read_s=t1 - t0, evaluate_s=t2 - t1, write_s=t3 - t2, sets=sets.m, output_mb=sink.tell() / 2**20)
    out.update(wall_s=time.perf_counter() - t0, cpu_s=_cpu() - c0, rss_mb=_rss_mb())
    if trace:
        out["tracemalloc_peak_mb"] = tracemalloc.get_traced_memory()[1] / 2**20
    print(json.dumps(out))


def _run(kind: str, args: list[str], trace: bool = False, stdout: Path | None = None) -> dict:
    cmd = [sys.executable, __file__, "--child", kind] + (["--trace"] if trace else []) + ["--"] + args
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    if stdout is not None:
        env["BENCH_STDOUT"] = str(stdout)
    t0, c0 = time.perf_counter(), _children_cpu()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    process_wall, process_cpu = time.perf_counter() - t0, _children_cpu() - c0
    if r.returncode != 0:
        raise SystemExit(f"child failed: {' '.join(cmd)}\n{r.stderr}")
    out = json.loads(r.stdout.strip().splitlines()[-1])
    out["process_wall_s"], out["process_cpu_s"] = process_wall, process_cpu  # the interpreter's start and exit included
    return out


def _verdict(wall: float, cpu: float, rss: float, budget) -> str:
    return (f"wall {wall:.2f} s, CPU {cpu:.2f} s, peak RSS {rss:.0f} MB (budget {budget[0]:g} s, {budget[1]:g} MB: "
            f"wall/budget {wall / budget[0]:.2f}, CPU/budget {cpu / budget[0]:.2f}, RSS/budget {rss / budget[1]:.2f})")


def bench_compare(rows: int, tmp: Path) -> None:
    from cppr_fab.app.robot_file import load_robot
    from cppr_fab.app.tracking_io import tracking_csv
    from cppr_fab.model.design import resolve
    from cppr_fab.model.tracking import tracking_points

    d = resolve(load_robot(TABLE1).segments[0].design).design
    m = rows // (d.notches.n + 1)
    path = tmp / "measured.csv"
    path.write_text(tracking_csv(tracking_points(d, np.linspace(-3.0, 2.9, m))))
    n_rows = m * (d.notches.n + 1)
    print(f"compare: {n_rows} rows ({m} actuations × {d.notches.n + 1} points), {path.stat().st_size / 2**20:.1f} MB")
    r = _run("compare", [str(path)])
    t = _run("compare", [str(path)], trace=True)
    print(f"  read + compare: {_verdict(r['wall_s'], r['cpu_s'], r['rss_mb'], COMPARE_BUDGET)}; RSS before "
          f"reading {r['baseline_rss_mb']:.0f} MB, Python allocation peak {t['tracemalloc_peak_mb']:.0f} MB")
    c = _run("cli", ["compare", str(TABLE1), str(path), "-o", str(tmp / "out")])
    print(f"  whole command (imports, design, figure, compare.json): wall {c['wall_s']:.2f} s, CPU {c['cpu_s']:.2f} s, "
          f"peak RSS {c['rss_mb']:.0f} MB, exit {c['exit']}")


def bench_joints(n_sets: int, tmp: Path) -> None:
    from cppr_fab.app.robot_file import load_robot
    from cppr_fab.model.robot import resolve_robot

    rr = resolve_robot(load_robot(SEC5))
    rng = np.random.default_rng(0)
    cols = [rng.uniform(*rr.robot.z0_range, n_sets)]
    for s in rr.segments:
        cols += [rng.uniform(*s.q_range, n_sets), rng.uniform(-180.0, 180.0, n_sets)]
    a = np.column_stack(cols)
    npy, csv = tmp / "sets.npy", tmp / "sets.csv"
    np.save(npy, a)
    with open(csv, "w") as f:
        f.write("z0_mm,q1_mm,theta1_deg,q2_mm,theta2_deg\n")
        np.savetxt(f, a, fmt="%.10g", delimiter=",")
    print(f"simulate --joints: {n_sets} sets of the two-segment template ({csv.stat().st_size / 2**20:.0f} MB CSV, "
          f"{npy.stat().st_size / 2**20:.0f} MB .npy)")
    out = tmp / "out.csv"
    for path in (csv, npy):
        load = os.getloadavg()[0]
        c = _run("cli", ["simulate", str(SEC5), "--joints", str(path)], stdout=out)
        print(f"  whole command, {path.suffix} in, {out.stat().st_size / 2**20:.0f} MB of CSV written to a file "
              f"(load {load:.1f}): {_verdict(c['process_wall_s'], c['process_cpu_s'], c['rss_mb'], JOINTS_BUDGET)} "
              f"(the process from its start; from main() {c['wall_s']:.2f} s wall, {c['cpu_s']:.2f} s CPU), exit {c['exit']}")
        print("    " + ("within the budget" if c["process_wall_s"] <= JOINTS_BUDGET[0] and c["rss_mb"] <= JOINTS_BUDGET[1] else
                        "OVER the budget in wall time or memory") + (" (CPU time within it)" if c["process_cpu_s"] <= JOINTS_BUDGET[0]
                                                                       else " (CPU time over it too)"))
    p = _run("joints", [str(csv)])
    t = _run("joints", [str(csv)], trace=True)
    print(f"  .csv split: read and bound {p['read_s']:.2f} s, evaluate {p['evaluate_s']:.2f} s, write "
          f"{p['write_s']:.2f} s ({p['output_mb']:.0f} MB of CSV); RSS before reading {p['baseline_rss_mb']:.0f} MB, "
          f"peak {p['rss_mb']:.0f} MB, Python allocation peak {t['tracemalloc_peak_mb']:.0f} MB")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rows", type=int, default=100_000)
    ap.add_argument("--sets", type=int, default=1_000_000)
    ap.add_argument("--child")
    ap.add_argument("--trace", action="store_true")
    ap.add_argument("rest", nargs="*")
    args = ap.parse_args(argv)
    if args.child:
        child(args.child, args.rest, args.trace)
        return 0
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory(prefix="cppr-bench-inputs-") as tmp:
        bench_compare(args.rows, Path(tmp))
        bench_joints(args.sets, Path(tmp))
    print(f"load average {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
