"""What every command pays before its own work: the libraries' imports, against the 0.6 s budget
of ``check`` and ``simulate`` (issue 9; #23 item 4).

Run: ``python bench/bench_startup.py [--runs 5] [--templates table1_nitinol,...]``

For each template, whole ``cppr-fab check`` and ``simulate`` processes (as bench_build's process
part runs them), best and median CPU seconds (user + system) of ``--runs``; and the floor: a process
that only imports the libraries the command cannot do without — numpy, scipy.optimize (the root
finders), jsonschema (the design file), and scipy.interpolate for a design made from a target —
with what the CLI sets for itself (one OpenBLAS thread, the cyclic collector paused). The
difference is cppr-fab's own share: its modules' imports, reading the file, resolving the design and
the command's work. CPU seconds rather than wall: five processes share this 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BUDGET_S = 0.6
LIBS = "numpy, scipy.optimize, jsonschema"


def _env() -> dict:
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PYTHONPATH=str(REPO))
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # as a user runs it: bytecode cache on
    return env


def cpu_seconds(argv: list[str]) -> float:
    """User + system CPU seconds of one child process."""
    c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    r = subprocess.run([sys.executable, *argv], cwd=REPO, env=_env(), stdout=subprocess.DEVNULL,
                       stderr=subprocess.PIPE, text=True)
    c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if r.returncode not in (0, 1):  # 1: a check failed, still a whole run
        raise SystemExit(f"{' '.join(argv)} exited {r.returncode}: {r.stderr[-400:]}")
    return (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime)


def floor_argv(interpolate: bool) -> list[str]:
    libs = LIBS + (", scipy.interpolate" if interpolate else "")
    return ["-c", f"import gc; gc.disable(); import {libs}"]


def commands(path: Path, joints: Path) -> dict[str, list[str]]:
    data = json.loads(path.read_text())
    if "segments" in data:
        joints.write_text(json.dumps([{"z0_mm": 0.0, "segments": [{"q_mm": 0.5, "theta_deg": 30.0 * s}
                                                                  for s in range(len(data["segments"]))]}]))
        sim = ["--joints", str(joints)]
    else:
        sim = ["--q=-1,0,1"]
    run = ["-m", "cppr_fab"]
    return {"check": run + ["check", str(path)], "simulate": run + ["simulate", str(path), *sim]}


def from_target(path: Path) -> bool:
    data = json.loads(path.read_text())
    return any("target" in d for d in data.get("segments", [data]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--templates", default="", help="comma-separated template names (default: all)")
    args = ap.parse_args()
    names = [n for n in args.templates.split(",") if n] or sorted(
        p.stem for p in (REPO / "templates").glob("*.json") if p.stem != "table1_space")
    print(f"load average {os.getloadavg()[0]:.2f}; CPU seconds, best / median of {args.runs}; budget {BUDGET_S} s")
    floors = {}
    for interp in (False, True):
        t = [cpu_seconds(floor_argv(interp)) for _ in range(args.runs)]
        floors[interp] = min(t)
        print(f"floor: import {LIBS}{' + scipy.interpolate' if interp else ''}: {min(t):.3f} / "
              f"{statistics.median(t):.3f}")
    with tempfile.TemporaryDirectory(prefix="bench-startup-") as tmp:
        joints = Path(tmp) / "joints.json"
        print(f"{'template':32s} {'command':9s} {'best':>6s} {'median':>6s} {'floor':>6s} {'own':>6s}  budget")
        for name in names:
            path = REPO / "templates" / f"{name}.json"
            floor = floors[from_target(path)]
            for cmd, argv in commands(path, joints).items():
                t = [cpu_seconds(argv) for _ in range(args.runs)]
                best, med = min(t), statistics.median(t)
                verdict = "ok" if best <= BUDGET_S else ("below the floor" if floor > BUDGET_S else "over")
                print(f"{name:32s} {cmd:9s} {best:6.3f} {med:6.3f} {floor:6.3f} {best - floor:6.3f}  {verdict}",
                      flush=True)
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
