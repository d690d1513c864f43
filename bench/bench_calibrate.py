"""Timing of ``calibrate``'s fit: four terms on 10 q × 2 passes × 10 notches (Table I nitinol).

Run: python bench/bench_calibrate.py. The issue's budget: under 2 s on this machine for the fit
of clearance, friction, depth_offset and modulus_ratio (the hold-out refit is timed apart: the
command runs both). Prints the best of three and the ratio to the budget. Timing lives here,
never in the unit tests.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from cppr_fab.app.design_file import load_design
from cppr_fab.model import as_built as ab
from cppr_fab.model import calibration as cal
from cppr_fab.model.design import resolve

ROOT = Path(__file__).resolve().parents[1]
BUDGET_S = 2.0
NAMES = ("clearance", "friction", "depth_offset", "modulus_ratio")


def main() -> None:
    r = resolve(load_design(ROOT / "templates" / "table1_nitinol.json"))
    d = r.design
    truth = ab.AsBuilt(clearance=0.08, friction=0.1, depth_offset_outer=0.02, depth_offset_inner=0.02,
                       modulus_ratio=1.1 * d.inner.E / d.outer.E)
    q = np.linspace(-0.8 * r.q, 0.8 * r.q, 10)
    qq, s = np.r_[q, q], np.r_[np.full(10, ab.OUT), np.full(10, ab.BACK)]
    b = cal.model_bases(d, truth, qq, s)
    data = cal.Data(q=qq, direction=s, bases=b + np.random.default_rng(0).normal(0, 0.05, b.shape))
    print(f"{d.name}: {d.notches.n} notches, {q.size} q x 2 passes, fit {', '.join(NAMES)}")
    for what, fn in (("fit", lambda: cal.fit(d, data, NAMES)), ("hold-out refit", lambda: cal.holdout(d, data, NAMES))):
        times = []
        for _ in range(3):
            t = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t)
        best = min(times)
        note = f"  ({best / BUDGET_S:.2f} of the {BUDGET_S:g} s budget)" if what == "fit" else ""
        print(f"  {what:>15}: {best * 1e3:8.1f} ms best of 3{note}")
    f = cal.fit(d, data, NAMES)
    for name, v, h in zip(f.names, f.values, f.ci95):
        print(f"  {name:>15} = {v:.4g} ± {h:.2g}")
    robot_segment()


def robot_segment() -> None:
    """calibrate --segment 1 of the Sec. V robot: its coupled pairs (segment 2 held straight)."""
    from cppr_fab.app.robot_file import load_robot
    from cppr_fab.model.robot import resolve_robot

    rr = resolve_robot(load_robot(ROOT / "templates" / "sec5_two_segment_nitinol.json"))
    seg, base = rr.segments[0], cal.held_pairs(rr, 0)
    d = seg.design
    truth = ab.AsBuilt(clearance=0.05, friction=0.1, depth_offset_outer=0.02, depth_offset_inner=0.02)
    q = np.linspace(-0.8 * seg.resolved.q, 0.8 * seg.resolved.q, 10)
    qq, s = np.r_[q, q], np.r_[np.full(10, ab.OUT), np.full(10, ab.BACK)]
    b = cal.model_bases(d, truth, qq, s, base)
    data = cal.Data(q=qq, direction=s, bases=b + np.random.default_rng(0).normal(0, 0.05, b.shape))
    names = NAMES[:3]
    times = []
    for _ in range(3):
        t = time.perf_counter()
        cal.fit(d, data, names, base=base)
        times.append(time.perf_counter() - t)
    print(f"{d.name} (robot segment 1, coupled): {d.notches.n} notches, {q.size} q x 2 passes, fit {', '.join(names)}")
    print(f"  {'fit':>15}: {min(times) * 1e3:8.1f} ms best of 3")


if __name__ == "__main__":
    main()
