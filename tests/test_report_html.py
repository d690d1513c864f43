"""report.html in a real browser: Debian's Chromium, headless, with the network blocked.

The page is loaded from file://; every request that is not file:// is aborted and recorded (there
must be none: the page is self-contained). The q slider (a robot: every joint's slider) is moved
with the keyboard as a user would, the tip the page shows is read back as text and compared with
``cppr-fab simulate`` (``--q`` for a pair, ``--joints`` for a robot) run on the same values; the
console must hold no error and a screenshot is saved where CI keeps it (out/ci-artifacts/).

Chromium is driven by Python playwright (the ``test`` extra) with the system binary
(/usr/bin/chromium, ``apt-get install chromium``; no browser is downloaded). Without Chromium the
browser tests skip, except in CI (``CI`` set), where they fail: .ci/run installs it.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cppr_fab.app.cli import main
from cppr_fab.report.html import split_at_planes
from cppr_fab.report.html_kinematics import q_grid

ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = ROOT / "out" / "ci-artifacts"
CHROMIUM = os.environ.get("CPPR_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync"]
#: the page prints tip coordinates to 6 decimals (rounding error ≤ 5e-7 mm) from float64 values
#: that agree with simulate's to ~1e-12 mm (same solver; the robot's transforms composed in JS):
#: within the 1e-6 mm the issue asks
TOL_MM = 1e-6


def _cli(*args: str) -> tuple[int, str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(list(args))
    return code, out.getvalue()


@pytest.fixture(scope="module")
def browser():
    if CHROMIUM is None:
        if os.environ.get("CI"):
            pytest.fail("chromium not found: CI must install the Debian package chromium (.ci/run does)")
        pytest.skip("chromium not installed (apt-get install chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.fail("playwright is missing: install the test extra (pip install -e '.[test]')")
    with sync_playwright() as pw, tempfile.TemporaryDirectory(prefix="cppr-chromium-") as profile:
        ctx = pw.chromium.launch_persistent_context(profile, executable_path=CHROMIUM, headless=True, args=FLAGS,
                                                    viewport={"width": 1400, "height": 1000})
        yield ctx
        ctx.close()


def open_page(ctx, path: Path):
    """The page at ``path`` with the network blocked; returns (page, console messages, blocked URLs)."""
    page = ctx.new_page()
    messages, blocked = [], []
    page.on("console", lambda m: messages.append((m.type, m.text)))
    page.on("pageerror", lambda e: messages.append(("error", f"uncaught: {e}")))

    def route(r):
        if r.request.url.startswith("file://"):
            r.continue_()
        else:
            blocked.append(r.request.url)
            r.abort()

    page.route("**/*", route)
    page.goto(path.as_uri())
    # the page marks itself: "numbers" once the readout works, "3d" once the view has rendered
    page.wait_for_selector("body[data-ready='3d'], body[data-ready='no-webgl']", state="attached", timeout=60000)
    assert page.get_attribute("body", "data-ready") == "3d", page.inner_text("#status")
    return page, messages, blocked


def set_slider(page, sid: str, index: int) -> None:
    """Move range input ``sid`` to stop ``index``: playwright sets the value and fires the input
    event a drag fires; one step further by the keyboard (→ or ←), as a user would nudge it."""
    box = page.locator(f"#slider-{sid}")
    box.fill(str(index - 1 if index > 0 else 1))
    box.press("ArrowRight" if index > 0 else "ArrowLeft")
    assert int(box.input_value()) == index


def number(page, sel: str) -> float:
    return float(page.inner_text(sel).split()[0])


def drawn_tip_agrees(page, tip) -> None:
    """The drawing's tip (the page's own arcs from float32 κ) within 1e-3 mm of the exact tip shown:
    float32 κ carries a relative 6e-8, over ~200 mm of robot a few 1e-5 mm."""
    drawn = [float(v) for v in page.get_attribute("body", "data-drawn-tip").split()]
    assert np.max(np.abs(np.subtract(drawn, tip))) <= 1e-3, (drawn, tip)


def no_errors(messages, blocked):
    assert blocked == [], f"the page asked the network for {blocked}"
    errors = [t for kind, t in messages if kind == "error"]
    assert errors == [], errors


# --------------------------------------------------------------------------- builds


@pytest.fixture(scope="module")
def pair_build(tmp_path_factory):
    out = tmp_path_factory.mktemp("html")
    assert main(["build", "--no-step", str(ROOT / "templates" / "table1_nitinol.json"), "-o", str(out), "-q"]) == 0
    return out / "table1_nitinol"


@pytest.fixture(scope="module")
def robot_build(tmp_path_factory):
    out = tmp_path_factory.mktemp("html-robot")
    assert main(["build", "--no-step", str(ROOT / "templates" / "sec5_two_segment_nitinol.json"), "-o", str(out), "-q"]) == 0
    return out / "sec5_two_segment_nitinol"


def page_data(path: Path) -> dict:
    text = path.read_text("utf-8")
    return json.loads(re.search(r'<script type="application/json" id="cppr-data">(.*?)</script>', text, re.S).group(1))


def test_pair_page_is_listed_and_small(pair_build):
    report = json.loads((pair_build / "report.json").read_text())
    assert "report.html" in report["files"]
    assert (pair_build / "report.html").stat().st_size < 5e6


def test_robot_page_within_5_mb(robot_build):
    size = (robot_build / "report.html").stat().st_size
    assert size <= 5_000_000, f"robot report.html is {size / 1e6:.2f} MB"
    assert "report.html" in json.loads((robot_build / "report.json").read_text())["files"]


def test_pair_slider_tip_matches_simulate(browser, pair_build):
    page, messages, blocked = open_page(browser, pair_build / "report.html")
    stops = len(page_data(pair_build / "report.html")["kinematics"]["segments"][0]["q"])
    shown = []
    for index in (0, stops // 3, stops - 1):
        set_slider(page, "q1", index)
        shown.append((page.inner_text("#value-q1").split()[0],
                      [number(page, f"#tip-{a}") for a in ("x", "z", "angle")]))
        drawn_tip_agrees(page, [shown[-1][1][0], 0.0, shown[-1][1][1]])  # both in the base frame
    # simulate given the q texts the page shows, once for all of them
    code, out = _cli("simulate", str(ROOT / "templates" / "table1_nitinol.json"), "--q",
                     ",".join(q for q, _ in shown), "--json")
    assert code == 0
    for (q, got), want in zip(shown, json.loads(out)["results"]):
        assert float(q) == want["q_mm"]
        assert abs(got[0] - want["tip_x_mm"]) <= TOL_MM, q
        assert abs(got[1] - want["tip_z_mm"]) <= TOL_MM, q
        assert abs(got[2] - want["tip_angle_deg"]) <= 1e-6, q  # degrees, printed to 6 decimals
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "report-html-table1_nitinol.png"))
    no_errors(messages, blocked)
    page.close()


def test_robot_sliders_tip_matches_simulate_joints(browser, robot_build, tmp_path):
    page, messages, blocked = open_page(browser, robot_build / "report.html")
    k = page_data(robot_build / "report.html")["kinematics"]
    # three joint sets: every slider moved, θ differences that wrap around 360°
    sets = [{"z0": 0, "q1": 0, "theta1": 0, "q2": 0, "theta2": 0},
            {"z0": len(k["z0"]) // 2, "q1": len(k["q_axes"][0]) - 1, "theta1": 5, "q2": 2, "theta2": 20},
            {"z0": len(k["z0"]) - 1, "q1": 3, "theta1": 22, "q2": len(k["q_axes"][1]) - 1, "theta2": 1}]
    joints, shown = [], []
    for s in sets:
        for sid, index in s.items():
            set_slider(page, sid, index)
        val = {sid: float(page.inner_text(f"#value-{sid}").split()[0]) for sid in s}
        joints.append({"z0_mm": val["z0"], "segments": [{"q_mm": val["q1"], "theta_deg": val["theta1"]},
                                                        {"q_mm": val["q2"], "theta_deg": val["theta2"]}]})
        shown.append([number(page, f"#tip-{a}") for a in "xyz"])
        drawn_tip_agrees(page, shown[-1])
    path = tmp_path / "joints.json"
    path.write_text(json.dumps(joints))
    code, out = _cli("simulate", str(ROOT / "templates" / "sec5_two_segment_nitinol.json"), "--joints", str(path),
                     "--json")
    assert code == 0
    for js, got, r in zip(joints, shown, json.loads(out)["results"]):
        assert np.max(np.abs(np.subtract(got, r["tip_mm"]))) <= TOL_MM, (js, got, r["tip_mm"])
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "report-html-sec5_two_segment_nitinol.png"))
    no_errors(messages, blocked)
    page.close()


# --------------------------------------------------------------------------- the page's pieces


@settings(max_examples=60, deadline=None)
@given(st.floats(-30, 30), st.floats(0.01, 40), st.integers(2, 120))
def test_q_grid_stops_are_3_decimal_values_covering_the_range(lo, width, steps):
    hi = lo + width
    g = q_grid(lo, hi, steps, (0.0,))
    assert g == sorted(set(g))
    assert all(float(f"{x:.3f}") == x for x in g)  # the page's text is the very double simulate parses
    assert lo - 5e-4 <= g[0] <= lo + 1e-3 and hi - 1e-3 <= g[-1] <= hi + 5e-4  # the ends, rounded inward
    assert all(lo - 5e-4 <= x <= hi + 5e-4 for x in g)
    if lo <= 0.0 <= hi and min(-lo, hi) > 1e-3:
        assert 0.0 in g
    # no gap wider than twice the requested even split (a round step is within ×√2.5 of it)
    assert np.max(np.diff(g), initial=0.0) <= 2 * width / (steps - 1) + 2e-3


def _area(v, f):
    t = v[f]
    return 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1).sum()


def _volume(v, f):  # divergence theorem, independent of trimesh
    t = v[f]
    return np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6.0


def test_split_at_planes_cuts_every_crossing_triangle_and_keeps_the_surface():
    import trimesh

    tube = trimesh.creation.annulus(r_min=1.0, r_max=1.5, height=40.0, sections=24)  # z from -20 to 20
    planes = [-13.3, -2.0, 0.5, 7.77, 19.0]
    v, f = split_at_planes(tube.vertices, tube.faces, planes)
    z = v[f][:, :, 2]
    for z0 in planes:
        assert not np.any((z.min(axis=1) < z0 - 1e-9) & (z.max(axis=1) > z0 + 1e-9))
    # same surface: area and enclosed volume to round-off (1e-9 relative)
    assert abs(_area(v, f) - _area(tube.vertices, tube.faces)) <= 1e-9 * _area(tube.vertices, tube.faces)
    assert abs(_volume(v, f) - _volume(tube.vertices, tube.faces)) <= 1e-9 * abs(_volume(tube.vertices, tube.faces))


def test_page_bytes_are_deterministic(pair_build, tmp_path):
    out = tmp_path / "again"
    assert main(["build", "--no-step", str(ROOT / "templates" / "table1_nitinol.json"), "-o", str(out), "-q"]) == 0
    assert (out / "table1_nitinol" / "report.html").read_bytes() == (pair_build / "report.html").read_bytes()


def test_no_figures_build_writes_no_page(tmp_path):
    assert main(["build", "--no-step", str(ROOT / "templates" / "design1_square_base_first.json"), "-o", str(tmp_path), "-q",
                 "--no-figures"]) == 0
    assert not (tmp_path / "design1_square_base_first" / "report.html").exists()


def test_page_fetches_nothing_by_construction(pair_build):
    text = (pair_build / "report.html").read_text("utf-8")
    # no element loads a resource: every src/href is absent or a fragment, and the CSP forbids fetches
    assert not re.search(r"<(script|link|img|iframe)[^>]+(src|href)=", text, re.I)
    assert "connect-src 'none'" in text and "default-src 'none'" in text


def test_decimate_keeps_small_meshes_exact_and_reduces_large_ones():
    from cppr_fab.fabrication.meshes import build_meshes
    from cppr_fab.model.design import resolve
    from cppr_fab.app.robot_file import load_robot
    from cppr_fab.report.html import decimate

    tube = build_meshes(resolve(load_robot(ROOT / "templates" / "table1_nitinol.json").segments[0].design).design).outer
    v, f, how = decimate(tube.vertices, tube.faces, max_faces=len(tube.faces))
    assert how == "exact" and np.array_equal(f, tube.faces) and np.allclose(v, tube.vertices, atol=1e-5)
    v, f, how = decimate(tube.vertices, tube.faces, max_faces=len(tube.faces) // 3)
    try:
        import fast_simplification  # noqa: F401 - the html extra
    except ImportError:
        assert how.startswith("exact") and len(f) == len(tube.faces)
        return
    assert how.startswith("decimated") and len(f) <= len(tube.faces) // 3 + 2
    # the decimated surface stays on the tube: every vertex within 0.1 mm of the stock's walls (bore
    # to OD, 4.02 x 0.16 mm). A display tolerance: the page's view of this 70 mm pair draws ~0.07 mm
    # per pixel; a collapse to a third of the triangles places vertices up to ~0.07 mm off the OD.
    r = np.hypot(v[:, 0], v[:, 1])
    assert np.all((r >= 2.01 - 0.16 - 0.1) & (r <= 2.01 + 0.1))
