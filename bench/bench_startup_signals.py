"""How long a starting ``cppr-fab`` is the Python interpreter alone, which no code of cppr-fab can
protect from a signal (Linux: read from /proc/<pid>/status, SigCgt).

Run: python bench/bench_startup_signals.py [runs]. For ``python -m cppr_fab --version`` it prints,
per run and as the median, the milliseconds from the process's start to

- Python's own SIGINT handler (before it, SIGINT or SIGTERM kill the process: exit -2 / -15,
  which a shell reports as 130 / 143, and nothing is printed);
- cppr-fab's handlers (before them and after Python's, SIGINT prints Python's KeyboardInterrupt
  traceback and SIGTERM kills silently; from them on every signal ends in one line and 130/143).

The gap between the two is the interpreter's site packages (an editable install's import hook,
for one) and the import of ``cppr_fab``'s package and its signal module.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from helpers import catches  # noqa: E402 (the startup tests' own /proc reader)


def one() -> tuple[float, float]:
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    t0 = time.perf_counter()
    p = subprocess.Popen([sys.executable, "-m", "cppr_fab", "--version"], stdout=subprocess.DEVNULL, env=env)
    python = ours = None
    while p.poll() is None and ours is None:
        now = time.perf_counter()
        if python is None and catches(p.pid, 2):
            python = now
        if catches(p.pid, 15):
            ours = now
    p.wait()
    return 1e3 * ((python or ours) - t0), 1e3 * (ours - t0)


def main() -> None:
    runs = int(sys.argv[1]) if len(sys.argv) > 1 else 15
    rows = [one() for _ in range(runs)]
    for py, ours in rows:
        print(f"Python's SIGINT handler at {py:7.1f} ms, cppr-fab's handlers at {ours:7.1f} ms")
    print(f"median of {runs}: Python's at {statistics.median(r[0] for r in rows):.1f} ms, cppr-fab's at "
          f"{statistics.median(r[1] for r in rows):.1f} ms (gap {statistics.median(r[1] - r[0] for r in rows):.1f} ms)")


if __name__ == "__main__":
    main()
