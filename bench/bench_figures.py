"""The report figures: CPU seconds of each PNG ``build`` renders, per template and per tube pair.

Run: ``python bench/bench_figures.py [--repeat 3] [--templates table1_nitinol,sec5_two_segment_nitinol]``

For each template the figures are rendered from what the build has already computed (resolved
design, sweep, tube meshes, the robot's workspace: not timed): importing matplotlib once, then each
pair's five report figures, its parts picture (and for a single pair the stiffness figure), and a
robot's workspace and poses figures, each the best of ``--repeat`` in CPU seconds. The total per
tube pair is what the figures add to ``build`` beside report.html (bench_html.py) and the
whole-process budget of issue 23 (``build`` − ``build --no-figures`` ≤ 1.0 s per pair, measured
by bench_build.py). The load average is printed: other work on this 2-core machine inflates
every time here.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def best_cpu(f, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        c = time.process_time()
        f()
        times.append(time.process_time() - c)
    return min(times)


def renderers(name: str) -> tuple[int, dict]:
    """(tube pairs, label → a function rendering one PNG) for the template ``name``."""
    from cppr_fab import checks
    from cppr_fab.app.robot_file import load_robot
    from cppr_fab.fabrication.meshes import build_meshes
    from cppr_fab.report import figures as plots, parts, robot_figures

    robot = load_robot(ROOT / "templates" / f"{name}.json")
    out = {}
    if robot.m == 1:
        from cppr_fab.checks.stiffness import stiffness_summary
        from cppr_fab.model.design import resolve
        from cppr_fab.report.stiffness import stiffness_png

        pairs = [resolve(robot.segments[0].design)]
        summary = stiffness_summary(pairs[0], curves=True)
        out["fig_stiffness.png"] = lambda: stiffness_png(summary)
    else:
        from cppr_fab.app.robot_build import with_transmission
        from cppr_fab.model.robot import resolve_robot
        from cppr_fab.model.workspace import workspace

        rr = with_transmission(resolve_robot(robot))
        w = workspace(rr, samples=8192)
        pairs = [s.resolved for s in rr.segments]
        out["fig_robot_workspace.png"] = lambda: robot_figures.workspace_png(rr, w)
        out["fig_robot_poses.png"] = lambda: robot_figures.poses_png(rr)
    for k, r in enumerate(pairs):
        sw, meshes = checks.sweep(r), build_meshes(r.design)
        tag = f"seg{k + 1} " if len(pairs) > 1 else ""
        for fig in plots.FIGURES:
            out[tag + fig] = lambda r=r, sw=sw, fig=fig: plots.render(r, (fig,), sw)
        out[tag + parts.FIGURE] = lambda r=r, m=meshes: parts.figure_parts(r.design, m)
    return len(pairs), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--templates", default="table1_nitinol,sec5_two_segment_nitinol")
    a = ap.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    import cppr_fab.app.build  # noqa: F401  (what a build has loaded before its figures: numpy, scipy, trimesh)
    import cppr_fab.fabrication.meshes  # noqa: F401

    c = time.process_time()
    import matplotlib.figure  # noqa: F401  (what the first figure of a build pays once)
    import mpl_toolkits.mplot3d  # noqa: F401
    print(f"import matplotlib: {time.process_time() - c:.3f} s CPU (once per build)")
    for name in a.templates.split(","):
        m, figs = renderers(name)
        next(iter(figs.values()))()  # fonts and caches, as the build's first figure loads them
        total = 0.0
        print(f"\n{name} ({m} tube pair{'s' if m > 1 else ''}), best of {a.repeat}, CPU s:")
        for label, f in figs.items():
            t = best_cpu(f, a.repeat)
            total += t
            print(f"  {label:34s} {t:6.3f}")
        print(f"  {'all figures':34s} {total:6.3f}  ({total / m:.3f} per tube pair)")
    print(f"\nload average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
