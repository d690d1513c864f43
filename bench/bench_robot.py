"""Speed of the multi-segment kinematics on the Sec. V two-segment template, and of IK on it and Table I.

Run: ``python bench/bench_robot.py [--repeat 5] [--targets 50] [--gap-targets 12]``

* forward kinematics: one vectorised call of :func:`kinematics.forward` on 10 000 random joint
  sets within the joint limits (budget 0.5 s, issue 10); best and median of ``--repeat``;
* inverse kinematics (issue 18 item 3, issue 19 item 7), per robot: the atlas (built once per
  robot, printed apart), then :func:`inverse.solve` per target over a set of reachable targets
  (tips of random joint sets) and unreachable ones (those tips pushed out, pulled in and thrown
  sideways, and far targets beyond the robot's length) — mean and worst per target against the
  budgets (50 ms mean, 200 ms worst), the evaluations (vectorised FK calls) used, and for the
  unreachable targets the gap of the reported nearest point to an unbounded solve (8 starts, 800
  evaluations) on ``--gap-targets`` of them.
Timings are wall-clock on this machine with whatever else runs on it (the load average is printed)
and the process's CPU time beside them; the ratio to the budget is printed so a reader sees the
margin at a glance.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from cppr_fab.app.robot_file import parse_robot  # noqa: E402
from cppr_fab.model import inverse as ik  # noqa: E402
from cppr_fab.model import kinematics as kin  # noqa: E402
from cppr_fab.model.robot import resolve_robot  # noqa: E402

FK_BUDGET_S, IK_BUDGET_S, IK_WORST_S = 0.5, 0.05, 0.2


def _targets(rr, n: int, seed: int):
    """n reachable targets (tips of random joint sets) and n off the workspace: other tips pushed
    out, pulled toward the base or thrown 25 mm sideways (a few of those land inside it again), and
    four beyond the robot's length."""
    rng = np.random.default_rng(seed)
    m = 2 * n
    q = np.stack([rng.uniform(*s.q_range, m) for s in rr.segments], axis=1)
    z0 = rng.uniform(*rr.robot.z0_range, m) if rr.robot.z0_range else np.zeros(m)
    tips = kin.forward(rr, kin.joints(z0, q, rng.uniform(-np.pi, np.pi, (m, rr.m)))).tip_position
    far = np.array([[1e6, 0, 0], [0, 0, -1e6], [0, 0, 400.0], [300.0, 300.0, 0]])
    other = tips[n:]
    kind = np.arange(len(other)) % 3
    moved = np.where((kind == 0)[:, None], other * [1.3, 1.3, 1.15],
                     np.where((kind == 1)[:, None], other * [0.4, 0.4, 0.5], other + rng.normal(size=other.shape) * 25))
    return tips[:n], np.concatenate([moved[: max(n - len(far), 0)], far])


def _ik_bench(rr, label: str, args) -> None:
    t, c = time.perf_counter(), time.process_time()
    at = ik.build_atlas(rr)
    print(f"IK {label}: atlas of {len(at.z)} samples, once per robot: {1e3 * (time.perf_counter() - t):.1f} ms wall, "
          f"{1e3 * (time.process_time() - c):.1f} ms CPU")
    reach, unreach = _targets(rr, args.targets, 1)
    ik.solve(rr, reach[0], atlas=at)  # warm the imports
    rows = {}
    for kind, targets in (("reachable", reach), ("off", unreach)):
        per, cpu, ev, sols = [], [], [], []
        for tgt in targets:
            t, c = time.perf_counter(), time.process_time()
            sol = ik.solve(rr, tgt, atlas=at)
            per.append(time.perf_counter() - t)
            cpu.append(time.process_time() - c)
            ev.append(sol.evaluations)
            sols.append(sol)
        rows[kind] = (per, cpu, ev, sols)
        ok = sum(s.reachable for s in sols)
        name = kind + " the workspace" if kind == "off" else kind
        print(f"  {name:>16} ({len(targets)}, {ok} reached): mean {1e3 * statistics.mean(per):.1f} ms, worst "
              f"{1e3 * max(per):.1f} ms wall; CPU mean {1e3 * statistics.mean(cpu):.1f}, worst {1e3 * max(cpu):.1f} ms; "
              f"evaluations mean {statistics.mean(ev):.1f}, most {max(ev)}"
              + (f"; worst residual {max(s.residual_mm for s in sols):.1e} mm" if kind == "reachable" else ""))
    per = rows["reachable"][0] + rows["off"][0]
    cpu = rows["reachable"][1] + rows["off"][1]
    mean, worst = statistics.mean(per), max(per)
    print(f"  all {len(per)} targets: mean {1e3 * mean:.1f} ms (budget {1e3 * IK_BUDGET_S:.0f}: "
          f"{mean / IK_BUDGET_S:.2f}), worst {1e3 * worst:.1f} ms (budget {1e3 * IK_WORST_S:.0f}: {worst / IK_WORST_S:.2f}) wall; CPU mean "
          f"{1e3 * statistics.mean(cpu):.1f} ms, worst {1e3 * max(cpu):.1f} ms; load average {os.getloadavg()[0]:.1f}")
    gaps = []
    saved = ik.MAX_STARTS, ik.MAX_NFEV, ik.MAX_EVALS
    try:
        ik.MAX_STARTS, ik.MAX_NFEV, ik.MAX_EVALS = 8, 100, 800
        pairs = list(zip(unreach, rows["off"][3]))
        for tgt, sol in pairs[::max(1, len(pairs) // max(args.gap_targets, 1))][:args.gap_targets]:
            if not sol.reachable:
                ref = ik.solve(rr, tgt, atlas=at)
                gaps.append((sol.residual_mm - ref.residual_mm, ref.residual_mm))
    finally:
        ik.MAX_STARTS, ik.MAX_NFEV, ik.MAX_EVALS = saved
    if gaps:
        worst = max(g / max(ik.NEAREST_MM, ik.NEAREST_SHARE * d) for g, d in gaps)
        print(f"  nearest point of {len(gaps)} unreachable targets against unbounded solves: largest gap "
              f"{max(g for g, _ in gaps):.2e} mm, {100 * max(g / d for g, d in gaps):.3f} % of the distance; "
              f"largest share of the allowance (max({ik.NEAREST_MM} mm, {100 * ik.NEAREST_SHARE:.1f} %)): {worst:.2f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--targets", type=int, default=50)
    ap.add_argument("--gap-targets", type=int, default=25)
    args = ap.parse_args(argv)
    data = json.loads((REPO / "templates" / "sec5_two_segment_nitinol.json").read_text())
    t = time.perf_counter()
    rr = resolve_robot(parse_robot(data))
    print(f"resolve the template (design both segments and the transmission): {time.perf_counter() - t:.3f} s")
    rng = np.random.default_rng(0)
    m = 10_000
    q = np.stack([rng.uniform(*s.q_range, m) for s in rr.segments], axis=1)
    th = rng.uniform(-np.pi, np.pi, (m, rr.m))
    j = kin.joints(rng.uniform(*rr.robot.z0_range, m), q, th)
    times, cpu = [], []
    for _ in range(args.repeat):
        t, c = time.perf_counter(), time.process_time()
        kin.forward(rr, j)
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    best, med = min(times), statistics.median(times)
    print(f"FK, 2 segments, {m} joint sets: best {best:.3f} s, median {med:.3f} s wall; best {min(cpu):.3f} s CPU "
          f"(budget {FK_BUDGET_S} s: best wall/budget {best / FK_BUDGET_S:.2f}; load average {os.getloadavg()[0]:.1f})")
    _ik_bench(rr, "two-segment template", args)
    _ik_bench(resolve_robot(parse_robot(json.loads((REPO / "templates" / "table1_nitinol.json").read_text()))),
              "Table I", args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
