"""Time the robot's capacity along its tip frame (checks/robot_capacity.py, `stiffness --joints`):
the six directions at a bent and the straight joint set of the Sec. V template, with and without
gravity, and the robot solves each took. Run: PYTHONPATH=. python bench/bench_robot_capacity.py"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from cppr_fab.app.robot_file import load_robot
from cppr_fab.checks import robot_capacity as rc
from cppr_fab.model import loads as ld
from cppr_fab.model import robot_loads as rl
from cppr_fab.model.robot import resolve_robot

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    rr = resolve_robot(load_robot(ROOT / "templates" / "sec5_two_segment_nitinol.json"))
    for z0, q, th in ((2.0, [1.0, 1.0], [0.0, np.radians(60)]), (0.0, [0.0, 0.0], [0.0, 0.0])):
        su = rl.setup(rr, z0, q, th)
        for g in (None, (0.0, 0.0, -9.81)):
            t = time.perf_counter()
            rows = rc.tip_frame_capacities(su, ld.LoadCase(gravity=g))
            dt = time.perf_counter() - t
            print(f"z0={z0} q={q} theta={np.round(th, 3).tolist()} gravity={g}: {dt:.2f} s, "
                  f"{sum(r['solves'] for r in rows)} solves ({', '.join(str(r['solves']) for r in rows)})")


if __name__ == "__main__":
    main()
