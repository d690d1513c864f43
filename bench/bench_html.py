"""report.html: what the page costs the build, its size, and how fast headless Chromium opens it.

Run: ``python bench/bench_html.py [--repeat 3] [--opens 5] [--templates table1_nitinol,sec5_two_segment_nitinol]``

* build cost: for each template, the page alone as ``build`` makes it (best of ``--repeat``):
  the slider tables (:mod:`cppr_fab.report.html_kinematics`), the page meshes (decimation,
  plane splits, welding) and the whole page (:func:`pair_page` / :func:`robot_page`), against the
  meshes, checks and workspace the build has already computed (not timed). Budget: small beside
  the build (≤ 0.3 s a pair, ≤ 1.0 s a two-segment robot on the 2-core machine).
* size: bytes of the page (budget for the robot template: ≤ 5 MB) and what makes them up.
* open: ``--opens`` fresh loads of the page in Debian's Chromium, headless (the test's flags), each
  in a new page: the page's own marks (ms since navigation start: document parsed, numbers shown,
  three.js imported, scene built, tubes bent, first frame rendered) and the median. Budget: first
  frame ≤ 2 s. The machine's load average is printed before and after: other work on this 2-core
  machine inflates every time here.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync"]


CPU = {}  # the best run's CPU seconds per timed label (less sensitive to other work than wall time)


def best(f, repeat: int, label: str = "") -> tuple[float, object]:
    out, times = None, []
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        out = f()
        times.append((time.perf_counter() - t, time.process_time() - c))
    wall, cpu = min(times)
    CPU[label] = cpu
    return wall, out


def build_inputs(name: str):
    """What ``build`` has computed when it writes the page (not timed)."""
    from cppr_fab.app.robot_file import load_robot

    robot = load_robot(ROOT / "templates" / f"{name}.json")
    if robot.m == 1:
        from cppr_fab import checks
        from cppr_fab.app.build import base_report
        from cppr_fab.fabrication import meshes as geometry
        from cppr_fab.model.design import resolve

        resolved = resolve(robot.segments[0].design)
        sw = checks.sweep(resolved)
        report = base_report(resolved)
        report["checks"] = [c.to_dict() for c in checks.run_checks(resolved, sw=sw)]
        report["q_range"] = checks.q_range_to_json(resolved, sw)
        return "pair", (resolved, report, geometry.build_meshes(resolved.design))
    from cppr_fab import checks
    from cppr_fab.app.build import base_report
    from cppr_fab.app.robot_build import robot_report, with_transmission
    from cppr_fab.checks.robot import cross_checks
    from cppr_fab.fabrication import meshes as geometry
    from cppr_fab.model.robot import resolve_robot
    from cppr_fab.model.workspace import workspace

    rr = with_transmission(resolve_robot(robot))
    w = workspace(rr, samples=8192)
    seg_reports = []
    for s in rr.segments:
        rep = base_report(s.resolved)
        rep["checks"] = [c.to_dict() for c in checks.run_checks(s.resolved)]
        seg_reports.append(rep)
    rep = robot_report(rr, w.to_dict(), cross_checks(rr), [r["checks"] for r in seg_reports])
    return "robot", (rr, rep, seg_reports, [geometry.build_meshes(s.design) for s in rr.segments], w.tips)


def build_cost(name: str, repeat: int, out_dir: Path) -> Path:
    from cppr_fab.report import html
    from cppr_fab.report.html_kinematics import pair_grid, robot_grid

    kind, args = build_inputs(name)
    if kind == "pair":
        resolved, report, meshes = args
        qr = report["q_range"]
        t_grid, _ = best(lambda: pair_grid(resolved, qr["q_min"], qr["q_max"]), repeat)
        planes = html.bend_planes([resolved.design])
        t_mesh, _ = best(lambda: [html._mesh_entry(t, getattr(meshes, t), 0, t, planes) for t in ("outer", "inner")], repeat)
        t_page, page = best(lambda: html.pair_page(*args), repeat, "page")
    else:
        rr, rep, seg_reports, seg_meshes, tips = args
        t_grid, _ = best(lambda: robot_grid(rr), repeat)
        planes = html.bend_planes([s.design for s in rr.segments])
        t_mesh, _ = best(lambda: [html._mesh_entry(t, getattr(m, t), 0, t, planes) for m in seg_meshes
                                  for t in ("outer", "inner")], repeat)
        t_page, page = best(lambda: html.robot_page(*args), repeat, "page")
    path = out_dir / f"{name}.html"
    path.write_bytes(page)
    vendor = sum(len(html._vendor(f"vendor/{f}").encode()) for f in ("three.core.min.js", "three.module.min.js",
                                                                      "OrbitControls.js"))
    print(f"{name:28s} page {t_page * 1e3:7.1f} ms wall, {CPU['page'] * 1e3:7.1f} ms CPU (slider tables {t_grid * 1e3:6.1f} ms, meshes {t_mesh * 1e3:6.1f} ms)"
          f"  size {len(page) / 1e6:5.2f} MB (three.js {vendor / 1e6:.2f} MB)")
    return path


def opens(paths: list[Path], n: int) -> None:
    from playwright.sync_api import sync_playwright

    chromium = os.environ.get("CPPR_CHROMIUM", "/usr/bin/chromium")
    with sync_playwright() as pw, tempfile.TemporaryDirectory() as profile:
        ctx = pw.chromium.launch_persistent_context(profile, executable_path=chromium, headless=True, args=FLAGS,
                                                    viewport={"width": 1400, "height": 1000})
        for path in paths:
            ready = []
            for _ in range(n):
                page = ctx.new_page()
                page.route("**/*", lambda r: r.continue_() if r.request.url.startswith("file://") else r.abort())
                page.goto(path.as_uri())
                page.wait_for_selector("body[data-ready='3d']", state="attached", timeout=60000)
                ready.append(float(page.get_attribute("body", "data-ready-ms")))
                marks = page.get_attribute("body", "data-marks")
                page.close()
            print(f"{path.stem:28s} first frame {statistics.median(ready):6.0f} ms median of {n} "
                  f"(min {min(ready):.0f}, max {max(ready):.0f}; last: {marks})")
        ctx.close()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--opens", type=int, default=5)
    ap.add_argument("--templates", default="table1_nitinol,sec5_two_segment_nitinol")
    a = ap.parse_args()
    print(f"load average before: {os.getloadavg()}")
    with tempfile.TemporaryDirectory() as tmp:
        paths = [build_cost(name, a.repeat, Path(tmp)) for name in a.templates.split(",")]
        if a.opens:
            opens(paths, a.opens)
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
