"""Speed of the STEP solids (extra ``step``): both tubes' B-rep and their three files per design size.

Run: ``python bench/bench_step.py [--repeat 3] [--sizes 15,200]``

For the laser families (radial and flat-table nitinol, cut as the beam cuts them, face by face) and a
printed circle family (a stack of z-prisms, face by face), per notch count n: the best of ``--repeat``
runs of both tubes' solids (``tube_shape``), then of writing ``outer.step``, ``inner.step`` and
``assembly.step``, wall and CPU seconds, and the files' size. The bench families repeat a few rows,
so a printed tube's few distinct sections are made once each (``fabrication/step_print.py``);
``print_circle_distinct`` (every row's h stretched by a different 1e-4·k) times the same tube with
no two notches alike. Budgets (the issue's): a 15-notch pair
≤ 1 s, n = 200 ≤ 10 s, solids and files together. The import of OpenCASCADE (``OCP``, paid once
per process that writes STEP) is timed apart in a fresh interpreter, and so is what STEP adds to
whole ``cppr-fab build --no-figures`` processes of Table I and the two-segment robot (written by
default when the extra is installed; ``--no-step`` skips it).
"""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "bench"))

from bench_build import family  # noqa: E402

BUDGET = {15: 1.0, 200: 10.0}


def _best(fn, repeat: int):
    best = None
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        out = fn()
        w, c = time.perf_counter() - w, time.process_time() - c
        if best is None or w < best[0]:
            best = (w, c, out)
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sizes", default="15,200")
    ap.add_argument("--families", default="nitinol_radial,nitinol_flat,print_circle,print_circle_distinct")
    ap.add_argument("--no-process", action="store_true", help="skip the whole-build timings")
    args = ap.parse_args()
    r = subprocess.run([sys.executable, "-c", "import time; t = time.perf_counter(); import OCP.BRepAlgoAPI, "
                        "OCP.STEPCAFControl; print(time.perf_counter() - t)"], capture_output=True, text=True)
    print(f"import OCP (fresh interpreter): {float(r.stdout):.2f} s")
    from cppr_fab.fabrication import step

    if not args.no_process:
        _processes(args.repeat)
    for name in args.families.split(","):
        for n in (int(s) for s in args.sizes.split(",")):
            d = _distinct(family(name.removesuffix("_distinct"), n)) if name.endswith("_distinct") else family(name, n)
            if d.fabrication.method == "laser":  # a long bench tube: a machine with the travel for it
                d = dataclasses.replace(d, fabrication=dataclasses.replace(d.fabrication, laser={"travel_mm": 2000.0}))
            ws, cs, shapes = _best(lambda: {t: step.tube_shape(d, t) for t in ("outer", "inner")}, args.repeat)
            wf, cf, files = _best(lambda: [step.tube_step_bytes(d, t, shapes[t]) for t in ("outer", "inner")]
                                  + [step.assembly_step_bytes(d, shapes)], args.repeat)
            total = ws + wf
            budget = BUDGET.get(n)
            verdict = "" if budget is None else f"  budget {budget:.0f} s: {'kept' if total <= budget else 'OVER'}"
            print(f"{name:21s} n = {n:4d}: solids {ws:6.2f} s (CPU {cs:6.2f}), files {wf:6.2f} s (CPU {cf:6.2f}), "
                  f"{sum(map(len, files)) / 1e6:6.1f} MB; total {total:6.2f} s{verdict}")


def _distinct(d):
    """The design with no two notch rows alike (row k's h stretched by 1 + 1e-4·k)."""
    rows = tuple(dataclasses.replace(r, h=r.h * (1 + 1e-4 * k)) for k, r in enumerate(d.notches.rows))
    return dataclasses.replace(d, notches=dataclasses.replace(d.notches, rows=rows))


def _processes(repeat: int) -> None:
    """Whole ``build --no-figures`` processes with and without STEP: wall and CPU (children's)."""
    import os
    import resource
    import tempfile

    for template in ("table1_nitinol", "sec5_two_segment_nitinol"):
        row = []
        for extra in ([], ["--no-step"]):
            best = None
            with tempfile.TemporaryDirectory() as tmp:
                for _ in range(repeat):
                    before = resource.getrusage(resource.RUSAGE_CHILDREN)
                    w = time.perf_counter()
                    subprocess.run([sys.executable, "-m", "cppr_fab", "build", str(REPO / "templates" / f"{template}.json"),
                                    "-q", "--no-figures", *extra, "-o", tmp], check=True, capture_output=True,
                                   env={**os.environ, "PYTHONPATH": str(REPO)})
                    w = time.perf_counter() - w
                    after = resource.getrusage(resource.RUSAGE_CHILDREN)
                    c = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
                    if best is None or w < best[0]:
                        best = (w, c)
            row.append(best)
        (w1, c1), (w0, c0) = row
        print(f"build --no-figures {template:26s}: with STEP {w1:6.2f} s (CPU {c1:6.2f}), --no-step {w0:6.2f} s "
              f"(CPU {c0:6.2f}); STEP adds {w1 - w0:5.2f} s (CPU {c1 - c0:5.2f})")


if __name__ == "__main__":
    main()
