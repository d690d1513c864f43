"""Cost of C611 (the laser files read back against the meshes) in every laser build.

Run: ``python bench/bench_laser_check.py [--repeat 3]``

For each laser template (and each segment of the two-segment robot): per tube, the time to write
its DXF and G-code and the time of :func:`cppr_fab.fabrication.laser_verify.verify_laser_files` on
them (best of ``--repeat``, CPU seconds of this process and wall seconds), then the whole robot build
(``build_robot``, no figures) once, with the check's share of it. Budget: the check costs at most
10 % of the build's CPU time. The machine's load average is printed: other work on this 2-core
machine inflates wall times, CPU times less so.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from cppr_fab.app.design_file import parse_design  # noqa: E402
from cppr_fab.app.robot_build import build_robot, with_transmission  # noqa: E402
from cppr_fab.app.robot_file import parse_robot  # noqa: E402
from cppr_fab.fabrication import laser  # noqa: E402
from cppr_fab.fabrication import meshes as geometry  # noqa: E402
from cppr_fab.fabrication.laser_verify import verify_laser_files  # noqa: E402
from cppr_fab.model.design import resolve  # noqa: E402
from cppr_fab.model.robot import resolve_robot  # noqa: E402

BUDGET_SHARE = 0.10


def _best(fn, repeat):
    cpu, wall = [], []
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return min(cpu), min(wall)


def _designs():
    out = []
    for p in sorted((REPO / "templates").glob("*.json")):
        data = json.loads(p.read_text())
        if "segments" in data:
            rr = with_transmission(resolve_robot(parse_robot(data)))
            out += [(f"{p.stem} segment {k + 1}", s.design) for k, s in enumerate(rr.segments)]
        elif data["fabrication"]["method"] == "laser":
            out.append((p.stem, resolve(parse_design(data)).design))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    total_check = 0.0
    print(f"{'design':44s} {'tube':5s} {'cuts':>5s} {'write cpu s':>11s} {'check cpu s':>11s} {'check wall s':>12s}")
    robot_check = 0.0
    for name, d in _designs():
        meshes = geometry.build_meshes(d)
        for t in ("outer", "inner"):
            files = {f"{t}.dxf": laser.dxf_bytes(d, t), f"{t}.nc": laser.gcode_text(d, t).encode()}
            w_cpu, _ = _best(lambda: (laser.dxf_bytes(d, t), laser.gcode_text(d, t)), args.repeat)
            c_cpu, c_wall = _best(lambda: verify_laser_files(d, t, getattr(meshes, t), files), args.repeat)
            cuts = len(laser.laser_job(d, t).notches)
            print(f"{name:44s} {t:5s} {cuts:5d} {w_cpu:11.3f} {c_cpu:11.3f} {c_wall:12.3f}")
            total_check += c_cpu
            if "segment" in name:
                robot_check += c_cpu
    data = json.loads((REPO / "templates" / "sec5_two_segment_nitinol.json").read_text())
    with tempfile.TemporaryDirectory(prefix="bench-laser-") as tmp:
        t, c = time.perf_counter(), time.process_time()
        build_robot(parse_robot(data), Path(tmp), figures=False, step=False)
        wall, cpu = time.perf_counter() - t, time.process_time() - c
    share = robot_check / cpu
    print(f"robot build (no figures): {cpu:.2f} s CPU, {wall:.2f} s wall; C611 on its four tubes {robot_check:.3f} s "
          f"CPU = {100 * share:.1f} % of the build (budget {100 * BUDGET_SHARE:.0f} %: "
          f"{'within' if share <= BUDGET_SHARE else 'OVER'})")
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0 if share <= BUDGET_SHARE else 1


if __name__ == "__main__":
    sys.exit(main())
