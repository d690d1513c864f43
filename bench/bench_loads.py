"""Speed of the loaded statics (docs/loads.md) on a 15-notch template.

Run: ``python bench/bench_loads.py [--repeat 7]``

* a loaded solve (:func:`statics.solve`, default 4 elements per notch) of
  ``templates/design6_square_s_shape.json`` (15 notches) at half its pull under a tip force of about
  half its strain capacity (budget 20 ms, issue 20);
* the 6 × 6 tip compliance at that state (:func:`compliance.compliance`, budget 50 ms);
* the same for Table I (10 notches);
* the Sec. V two-segment robot's 6 × 6 tip compliance (:func:`robot_statics.robot_compliance`,
  budget 100 ms) and its nonlinear loaded solve (:func:`robot_loads.respond` at q = (1, 1) mm,
  θ = (0, 1) rad under a 0.02 N tip force, with and without gravity; budget 100 ms, issue 20);
* the load capacity along ±x, ±y, ±z of the tip frame (:func:`load_capacity.tip_frame_capacities`,
  all six directions in one batched search) and the build's whole stiffness section of Table I
  (:func:`checks.stiffness.stiffness_summary` with its curves: compliance, capacity at q = 0 and the
  design point, deflection curves; and the figure apart), CPU seconds beside wall;
* ``run_checks`` of Table I with and without three design-file load cases (target ≤ 1.5×), the
  robot's C801–C804 in-process (three cases at its 16 joint samples, ``checks.robot_load_cases.run``;
  the extra a loaded check pays, target ≤ 0.3 s), and the ``cppr-fab check`` process of Table I and
  of the Sec. V robot with and without three load cases (target ≤ 1.5×).
Best and median wall-clock of ``--repeat`` runs with the process's CPU time beside them; the load
average is printed (2 cores shared with other work make wall-clock noisy).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from cppr_fab.app.design_file import load_design  # noqa: E402
from cppr_fab.model import compliance as cp  # noqa: E402
from cppr_fab.model import loads as ld  # noqa: E402
from cppr_fab.model import statics as stx  # noqa: E402
from cppr_fab.model.design import resolve  # noqa: E402
from cppr_fab.checks import load_capacity as lc  # noqa: E402

SOLVE_BUDGET_S, COMPLIANCE_BUDGET_S = 0.020, 0.050


def _time(fn, repeat):
    wall, cpu = [], []
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return min(wall), statistics.median(wall), statistics.median(cpu)


def _check_cpu(plain: Path, loaded_data: dict) -> dict:
    """Best child-process CPU (s) of 3 ``cppr-fab check`` runs of ``plain`` and of ``loaded_data``."""
    import json
    import resource
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        loaded_file = Path(tmp) / "three_loads.json"
        loaded_file.write_text(json.dumps(loaded_data))
        cpu = {}
        for label, path in (("plain", plain), ("loaded", loaded_file)):
            runs = []
            for _ in range(3):
                before = resource.getrusage(resource.RUSAGE_CHILDREN)
                subprocess.run([sys.executable, "-m", "cppr_fab", "check", str(path)], cwd=REPO, check=False,
                               stdout=subprocess.DEVNULL, env={**os.environ, "PYTHONPATH": str(REPO)})
                after = resource.getrusage(resource.RUSAGE_CHILDREN)
                runs.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
            cpu[label] = min(runs)
    return cpu


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=7)
    a = ap.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.2f}")
    for name in ("design6_square_s_shape", "table1_nitinol"):
        r = resolve(load_design(REPO / "templates" / f"{name}.json"))
        d = r.design
        ch = stx.chain(d, 0.5 * r.q)
        cap = lc.capacity(d, ch, (1, 0, 0, 0, 0, 0))
        f = 0.5 * (cap.warn or 1.0)
        case = ld.LoadCase(points=(ld.PointLoad(force=(f, 0.0, 0.0)),))
        st = stx.solve(ch, case)
        rows = [("loaded solve", lambda: stx.solve(ch, case), SOLVE_BUDGET_S),
                ("compliance 6x6", lambda: cp.compliance(st, d, case), COMPLIANCE_BUDGET_S)]
        print(f"{name}: {d.notches.n} notches × {ch.k} elements, q = {0.5 * r.q:.4g} mm, tip Fx = {f:.4g} N")
        for label, fn, budget in rows:
            best, med, cpu = _time(fn, a.repeat)
            print(f"  {label:15s} best {best * 1e3:7.2f} ms  median {med * 1e3:7.2f} ms  cpu {cpu * 1e3:7.2f} ms  "
                  f"budget {budget * 1e3:.0f} ms ({best / budget:.2f}×)")
        best, med, cpu = _time(lambda: lc.tip_frame_capacities(d, ch), max(1, a.repeat // 3))
        print(f"  {'capacity ±xyz':15s} best {best * 1e3:7.1f} ms  median {med * 1e3:7.1f} ms  cpu {cpu * 1e3:7.1f} ms "
              "(six tip-frame directions, every limit)")
    from cppr_fab.app.robot_file import load_robot
    from cppr_fab.model import robot_statics as rs
    from cppr_fab.model.robot import resolve_robot

    rr = resolve_robot(load_robot(REPO / "templates" / "sec5_two_segment_nitinol.json"))
    best, med, cpu = _time(lambda: rs.robot_compliance(rr, 0.0, [1.0, 1.0], [0.0, 1.0]), a.repeat)
    print(f"sec5 robot compliance 6x6   best {best * 1e3:7.2f} ms  median {med * 1e3:7.2f} ms  cpu {cpu * 1e3:7.2f} ms  "
          f"budget 100 ms ({best / 0.1:.2f}×)")
    from cppr_fab.model import robot_loads as rl
    from cppr_fab.model import robot_response as rresp

    su = rl.setup(rr, 0.0, [1.0, 1.0], [0.0, 1.0])
    for label, case in (("tip 0.02 N", ld.LoadCase(points=(ld.PointLoad(force=(0.02, 0.01, 0.0)),))),
                        ("+ gravity", ld.LoadCase(points=(ld.PointLoad(force=(0.02, 0.01, 0.0)),),
                                                  gravity=(0.0, 0.0, -9.81)))):
        r = rresp.respond(su, case)
        best, med, cpu = _time(lambda: rresp.respond(su, case), a.repeat)
        print(f"sec5 robot loaded solve, {label:10s} best {best * 1e3:7.2f} ms  median {med * 1e3:7.2f} ms  "
              f"cpu {cpu * 1e3:7.2f} ms  budget 100 ms ({best / 0.1:.2f}×); {r.x.size} unknowns, |deflection| "
              f"{float(np.linalg.norm(r.deflection)):.4g} mm")
    from cppr_fab.checks.stiffness import stiffness_summary
    from cppr_fab.report.stiffness import stiffness_png

    t1 = resolve(load_design(REPO / "templates" / "table1_nitinol.json"))
    summary = stiffness_summary(t1, curves=True)
    stiffness_png(summary)  # matplotlib's first-figure set-up is the build's, not the section's
    best, med, cpu = _time(lambda: stiffness_summary(t1, curves=True), max(1, a.repeat // 2))
    fbest, fmed, fcpu = _time(lambda: stiffness_png(summary), max(1, a.repeat // 2))
    print(f"table1 stiffness section: numbers best {best * 1e3:.0f} ms (cpu {cpu * 1e3:.0f} ms), figure best "
          f"{fbest * 1e3:.0f} ms (cpu {fcpu * 1e3:.0f} ms); target ≤ 300 ms for the section")
    import json

    from cppr_fab.app.design_file import parse_design
    from cppr_fab.checks import run_checks

    data = json.loads((REPO / "templates" / "table1_nitinol.json").read_text())
    plain = resolve(parse_design(data))
    data["loads"] = [{"name": "probe", "tip_force_N": [0.1, 0, 0]}, {"name": "side", "tip_force_N": [0, 0.2, 0]},
                     {"name": "tool", "tip_force_N": [0, 0, -0.3], "payload_g": 5, "gravity_m_s2": [0, 0, -9.81]}]
    loaded = resolve(parse_design(data))
    t0 = _time(lambda: run_checks(plain), 3)
    t1 = _time(lambda: run_checks(loaded), 3)
    print(f"table1 run_checks: {t0[0] * 1e3:.0f} ms plain, {t1[0] * 1e3:.0f} ms with three load cases "
          f"({t1[0] / t0[0]:.2f}× of the rules alone; cpu {t0[2] * 1e3:.0f} → {t1[2] * 1e3:.0f} ms)")
    # the measure: the `cppr-fab check` command, whole processes (best child CPU of 3)
    cpu = _check_cpu(REPO / "templates" / "table1_nitinol.json", data)
    print(f"table1 `cppr-fab check` process: cpu {cpu['plain']:.2f} s plain, {cpu['loaded']:.2f} s with three load "
          f"cases ({cpu['loaded'] / cpu['plain']:.2f}×, target 1.5×)")
    robot = json.loads((REPO / "templates" / "sec5_two_segment_nitinol.json").read_text())
    robot["loads"] = [{"name": "probe", "tip_force_N": [0.02, 0, 0]}, {"name": "side", "tip_force_N": [0, 0.05, 0]},
                      {"name": "push", "tip_force_N": [0, 0, -0.1], "at_mm": 100.0}]
    from cppr_fab.app.robot_file import parse_robot
    from cppr_fab.checks import robot_load_cases as rlc
    from cppr_fab.model.workspace import sample_joints

    rr3 = resolve_robot(parse_robot(robot))
    samples = rlc.samples_of(sample_joints(rr3, 8192))
    best, med, cpu3 = _time(lambda: rlc.run(rr3, samples), 3)
    print(f"sec5 robot C801–C804, 3 cases × {len(samples)} samples in-process: best {best * 1e3:.0f} ms, cpu "
          f"{cpu3 * 1e3:.0f} ms (target ≤ 300 ms: the loaded check's extra)")
    cpu = _check_cpu(REPO / "templates" / "sec5_two_segment_nitinol.json", robot)
    print(f"sec5 robot `cppr-fab check` process: cpu {cpu['plain']:.2f} s plain, {cpu['loaded']:.2f} s with three "
          f"load cases at 16 joint samples ({cpu['loaded'] / cpu['plain']:.2f}×, target 1.5×)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
