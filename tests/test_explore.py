"""``cppr-fab explore`` without a cluster: SPACE.json validation, the samplers, one candidate's
evaluation against independent computations, the Pareto front against a brute-force one, and a
one-variable space whose front's best is a serial scan's best."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from cppr_fab.app import explore_samplers as samplers
from cppr_fab.app.cli import main
from cppr_fab.app.explore_eval import candidate_design, design_hash, evaluate
from cppr_fab.model.workspace_measures import Region, coverage, revolved_area
from cppr_fab.app.explore_results import pareto_front
from cppr_fab.app.space_file import SpaceError, parse_space
from helpers import ROOT, template

TABLE1 = template("table1_nitinol")


def space(**changes) -> dict:
    """A small valid space on Table I's notch table (no design method: cheap candidates)."""
    out = {"name": "t1", "base": TABLE1, "variables": {"notches.c": {"range": [3.0, 3.5], "steps": 3}},
           "sampler": {"type": "grid"}, "objectives": [{"path": "workspace.reach_mm"}], "workspace_samples": 256}
    out.update(changes)
    return out


def _write(tmp_path, data) -> str:
    p = tmp_path / "space.json"
    p.write_text(json.dumps(data))
    return str(p)


# --------------------------------------------------------------------------- bad spaces


BAD = {
    "unknown variable": (dict(variables={"target.gamma": {"range": [0, 1]}}), "variables.target.gamma"),
    "empty range": (dict(variables={"notches.c": {"range": [3.2, 3.2]}}), "variables.notches.c.range"),
    "upside-down range": (dict(variables={"notches.c": {"range": [3.4, 3.2]}}), "variables.notches.c.range"),
    "range end the design refuses": (dict(variables={"strain_design": {"range": [0.01, 0.2]}}),
                                     "variables.strain_design.range[1]"),
    "unknown objective": (dict(objectives=[{"path": "workspace.reach"}]), "objectives[0].path"),
    "unknown stiffness objective": (dict(objectives=[{"path": "stiffness.capacity"}]), "objectives[0].path"),
    "laser time of a printed base": (dict(base=template("design2_circle_tip_first"),
                                          variables={"base_length": {"choices": [10.0]}},
                                          objectives=[{"path": "laser.beam_on_time_s"}]), "objectives[0].path"),
    "coverage without a region": (dict(objectives=[{"path": "workspace.target_coverage"}]), "objectives[0].path"),
    "target variable on a notch table": (dict(variables={"target.beta": {"range": [0.4, 0.6]}}),
                                         "variables.target.beta"),
    "bad base": (dict(base={**TABLE1, "base_length": -1}), "base.base_length"),
    "sampler without count": (dict(sampler={"type": "sobol"}), "sampler"),
    "no nesting stock": (dict(variables={"tubes": {"stock": [{"od": 4.02, "wall": 0.16}, {"od": 3.6, "wall": 0.1}],
                                                   "max_gap_mm": 0.05}}), "variables.tubes.stock"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_space_exits_2_naming_the_field_and_writes_nothing(case, tmp_path, capsys):
    changes, field = BAD[case]
    out = tmp_path / "out"
    assert main(["explore", _write(tmp_path, space(**changes)), "-o", str(out), "--workers", "0"]) == 2
    err = capsys.readouterr().err
    assert f": {field}" in err, err
    assert not out.exists()


def test_a_valid_space_reads():
    s = parse_space(space())
    assert [v.path for v in s.variables] == ["notches.c"] and s.objectives[0].goal == "max"


# --------------------------------------------------------------------------- samplers


def test_the_grid_is_every_combination_in_product_order():
    s = parse_space(space(variables={"notches.c": {"range": [3.0, 3.4], "steps": 3},
                                     "base_length": {"choices": [8.0, 12.0]}}))
    got = samplers.grid(s)
    assert got == [{"notches.c": c, "base_length": b} for c in (3.0, 3.2, 3.4) for b in (8.0, 12.0)]


@pytest.mark.parametrize("kind", ["sobol", "lhs"])
def test_quasi_random_samplers_are_seeded(kind):
    def cands(seed):
        return samplers.candidates(parse_space(space(sampler={"type": kind, "count": 16, "seed": seed},
                                                     variables={"notches.c": {"range": [3.0, 3.5]},
                                                                "base_length": {"range": [5.0, 15.0]}})))
    a, b, c = cands(3), cands(3), cands(4)
    assert a == b and a != c and len(a) == 16
    assert all(3.0 <= x["notches.c"] < 3.5 and 5.0 <= x["base_length"] < 15.0 for x in a)


def test_latin_hypercube_puts_one_point_in_each_stratum():
    # the defining property of an LHS, checked on the mapped values: each of the k equal slices of
    # every range holds exactly one of the k candidates
    k = 12
    s = parse_space(space(sampler={"type": "lhs", "count": k, "seed": 7},
                          variables={"notches.c": {"range": [3.0, 3.6]}, "base_length": {"range": [5.0, 17.0]}}))
    c = samplers.candidates(s)
    for path, lo, hi in (("notches.c", 3.0, 3.6), ("base_length", 5.0, 17.0)):
        slots = sorted(int((x[path] - lo) / (hi - lo) * k) for x in c)
        assert slots == list(range(k))


def test_unit_points_map_to_every_integer_and_choice():
    s = parse_space({**space(), "base": template("nitinol_radial_s_curve"),
                     "variables": {"target.n": {"range": [8, 10]}, "base_length": {"choices": [5.0, 9.0]}}})
    seen = {(samplers.from_unit(s, np.array([u, u]))["target.n"], samplers.from_unit(s, np.array([u, u]))["base_length"])
            for u in np.linspace(0, 1, 61)}
    assert {n for n, _ in seen} == {8, 9, 10} and {b for _, b in seen} == {5.0, 9.0}


def _fake_row(values):
    """An analytic two-objective row (no design): Optuna's determinism is the sampler's, not the model's."""
    x = values["notches.c"]
    return {"objectives": {"workspace.reach_mm": math.sin(3 * x), "q_range.peak_strain": (x - 3.2) ** 2},
            "failed": ["C301"] if x > 3.45 else []}


def test_nsga2_with_the_same_seed_asks_the_same_trials():
    def trials(seed):
        s = parse_space(space(sampler={"type": "nsga2", "trials": 24, "population": 6, "seed": seed},
                              variables={"notches.c": {"range": [3.0, 3.5]}},
                              objectives=[{"path": "workspace.reach_mm"}, {"path": "q_range.peak_strain"}]))
        study, asked = samplers.nsga2_study(s), []
        while len(study.trials) < 24:
            batch = [samplers.ask(study, s) for _ in range(6)]
            for trial, values in batch:
                samplers.tell(study, s, trial, _fake_row(values))
                asked.append(values["notches.c"])
        return asked
    a, b = trials(5), trials(5)
    assert a == b and trials(6) != a


# --------------------------------------------------------------------------- one candidate


def test_the_hash_ignores_key_order_and_name_and_sees_every_value():
    d = candidate_design(TABLE1, {"notches.c": 3.1})
    shuffled = json.loads(json.dumps(dict(reversed(list(d.items())))))
    assert design_hash(shuffled) == design_hash({**d, "name": "other"}) == design_hash(d)
    assert design_hash(candidate_design(TABLE1, {"notches.c": math.nextafter(3.1, 4)})) != design_hash(d)


def test_revolved_area_of_a_cone_and_a_sphere():
    # a segment from the axis to (R, h) sweeps a cone: lateral area π R √(R² + h²) (exact for a polyline)
    assert revolved_area(np.array([[0.0, 0.0], [3.0, 4.0]])) == pytest.approx(math.pi * 3 * 5, rel=1e-14)
    # a half circle of radius R from pole to pole sweeps a sphere, 4πR²; the 2000-gon's inscribed
    # surface is smaller by O((π/2000)²) ≈ 2.5e-6 relative
    t = np.linspace(0, math.pi, 2001)
    assert revolved_area(np.stack([2 * np.sin(t), 2 * np.cos(t)], axis=1)) == pytest.approx(16 * math.pi, rel=1e-5)


def test_coverage_against_points_on_and_off_the_revolved_surface():
    # the path: a quarter circle of radius 10 about (10, 0) in the x-z plane, revolved about z
    t = np.linspace(0, math.pi / 2, 400)
    path = np.stack([10 - 10 * np.cos(t), 10 * np.sin(t)], axis=1)
    rng = np.random.default_rng(0)
    tt, ph = rng.uniform(0.05, math.pi / 2 - 0.05, 40), rng.uniform(0, 2 * math.pi, 40)
    r, z = 10 - 10 * np.cos(tt), 10 * np.sin(tt)
    # on the surface, then 0.5 mm off it along the local normal of the circle (inside: toward its centre)
    on = np.stack([r * np.cos(ph), r * np.sin(ph), z], axis=1)
    off = np.stack([(r + 0.5 * np.cos(tt)) * np.cos(ph), (r + 0.5 * np.cos(tt)) * np.sin(ph), z - 0.5 * np.sin(tt)], axis=1)
    assert coverage(path, Region(tuple(map(tuple, on)), 0.01)) == 1.0  # chord sag 10·(π/800)²/2 ≈ 8e-5 mm
    assert coverage(path, Region(tuple(map(tuple, off)), 0.49)) == 0.0
    assert coverage(path, Region(tuple(map(tuple, off)), 0.51)) == 1.0
    assert coverage(path, Region(tuple(map(tuple, np.concatenate([on, off]))), 0.1)) == 0.5


def test_objectives_match_a_separate_solve_of_the_model():
    from cppr_fab.checks import actuation_range
    from cppr_fab.model import mechanics as mech
    from cppr_fab.model.design import resolve
    from cppr_fab.app.design_file import parse_design

    row = evaluate(TABLE1, {}, workspace_samples=256)
    assert row["status"] in ("pass", "warn") and row["problem"] is None
    r = resolve(parse_design(TABLE1))
    lo, hi = actuation_range(r)
    p = mech.notch_pairs(r.design)
    sh = mech.shape(p, mech.solve_q(p, np.linspace(lo, hi, 2001)), r.design.tip_length)
    # the objectives sample 201 actuations; a finer sweep's extremes lie within (Δq)² of theirs
    assert row["objectives"]["workspace.reach_mm"] == pytest.approx(np.abs(sh.x[:, -1]).max(), rel=1e-4)
    span = np.degrees(sh.theta[:, -1].max() - sh.theta[:, -1].min())
    assert row["objectives"]["workspace.tip_angle_range_deg"] == pytest.approx(span, rel=1e-4)
    assert row["objectives"]["tubes_stock.inner.lumen_mm"] == pytest.approx(3.50 - 2 * 0.15, abs=1e-12)


def test_failed_and_infeasible_candidates_are_rows_with_their_codes():
    # design 3 with Table II's own inner tube spins in the bore (C102, as tests/test_cli.py has it)
    spin = evaluate(template("design3_hexagon_arc160"), {"tubes": {"outer": {"od": 10.0, "wall": 1.0},
                                                                  "inner": {"od": 6.54, "wall": 1.0}}})
    assert spin["status"] == "fail" and "C102" in spin["failed"]
    hard = evaluate(template("nitinol_radial_s_curve"), {"strain_design": 0.001})  # no depth reaches it
    assert hard["status"] == "infeasible" and "strain limit unreachable" in hard["problem"] and all(v is None for v in hard["objectives"].values())


# --------------------------------------------------------------------------- the front


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 6), st.integers(0, 6), st.integers(0, 6)), min_size=1, max_size=40))
def test_the_front_is_the_brute_force_non_dominated_set(points):
    s = parse_space(space(objectives=[{"path": "workspace.reach_mm"}, {"path": "q_range.peak_strain"},
                                      {"path": "workspace.area_mm2", "goal": "max"}]))
    rows = [{"hash": f"{k:04d}", "status": "pass", "obj.workspace.reach_mm": float(a),
             "obj.q_range.peak_strain": float(b), "obj.workspace.area_mm2": float(c)} for k, (a, b, c) in enumerate(points)]
    vec = [(a, -b, c) for a, b, c in points]  # reach max, strain min, area max
    dominated = {i for i, v in enumerate(vec) for w in vec if all(x >= y for x, y in zip(w, v)) and w != v}
    first = {}
    for i, v in enumerate(vec):  # of equal vectors, the lowest hash (the first here) stands for them
        first.setdefault(v, i)
    want = {f"{i:04d}" for v, i in first.items() if i not in dominated}
    assert {r["hash"] for r in pareto_front(s, rows)} == want


def test_one_variable_front_best_is_the_serial_scans_best(tmp_path):
    betas = [float(b) for b in np.linspace(0.45, 0.7, 6)]
    s1 = space(base=template("nitinol_radial_s_curve"), variables={"target.beta": {"range": [0.45, 0.7], "steps": 6}})
    out = tmp_path / "o"
    assert main(["explore", _write(tmp_path, s1), "-o", str(out), "--workers", "0", "-q"]) == 0
    scan = [evaluate(s1["base"], {"target.beta": b}, workspace_samples=256) for b in betas]
    best = max((r for r in scan if r["status"] in ("pass", "warn")), key=lambda r: r["objectives"]["workspace.reach_mm"])
    front = sorted((out / "pareto").glob("*.json"))
    assert [p.stem for p in front] == [f"t1-{best['hash'][:12]}"]
    # the front's design file builds as it is written: checked, and its reach recomputed from it
    assert main(["check", str(front[0]), "--problems"]) == 0
    again = evaluate(json.loads(front[0].read_text()), {}, workspace_samples=256)
    assert again["objectives"]["workspace.reach_mm"] == pytest.approx(best["objectives"]["workspace.reach_mm"], rel=1e-9)
    assert "t1-" + best["hash"][:12] in (out / "explore.md").read_text()


def test_the_shipped_space_and_stock_catalogue_read():
    s = parse_space(json.loads((ROOT / "templates" / "table1_space.json").read_text()))
    assert len(samplers.candidates(s)) >= 200
    stock = json.loads((ROOT / "templates" / "stock" / "tube_stock.json").read_text())
    for kind, base in (("nitinol", TABLE1), ("printable", template("design2_circle_tip_first"))):
        got = parse_space(space(base=base, variables={"tubes": {"stock": stock[kind], "max_gap_mm": 0.6}}))
        pairs = got.variables[0].choices
        # independently: every ordered pair whose bore exceeds the inner OD by at most 0.6 mm
        want = sum(0 < (o["od"] - 2 * o["wall"]) - i["od"] <= 0.6 for o in stock[kind] for i in stock[kind])
        assert len(pairs) == want > 0
    assert {"outer": {"od": 4.02, "wall": 0.16}, "inner": {"od": 3.5, "wall": 0.15}} in parse_space(
        space(variables={"tubes": {"stock": stock["nitinol"], "max_gap_mm": 0.3}})).variables[0].choices


def test_the_template_is_on_or_dominated_by_the_front_of_a_space_around_it(tmp_path):
    from cppr_fab.app.explore_results import read_rows

    s1 = space(variables={"notches.c": {"choices": [3.0, 3.27, 3.5]}, "base_length": {"choices": [8.0, 10.0, 12.0]}},
               objectives=[{"path": "workspace.reach_mm"}, {"path": "workspace.tip_angle_range_deg"}])
    out = tmp_path / "o"
    assert main(["explore", _write(tmp_path, s1), "-o", str(out), "--workers", "0", "-q"]) == 0
    rows = read_rows(out / "results.parquet")
    own = [r for r in rows if r["hash"] == design_hash(TABLE1)]  # Table I itself is one of the nine
    assert len(rows) == 9 and len(own) == 1
    front = pareto_front(parse_space(s1), rows)
    keys = ("obj.workspace.reach_mm", "obj.workspace.tip_angle_range_deg")
    mine = [own[0][k] for k in keys]
    assert own[0] in front or any(all(f[k] >= m for k, m in zip(keys, mine)) for f in front)


def test_a_robot_space_evaluates_its_segments_and_writes_robot_design_files(tmp_path):
    robot = template("sec5_two_segment_nitinol")
    beta = robot["segments"][1]["target"]["beta"]
    s1 = {"name": "r", "base": robot, "variables": {"segments[1].target.beta": {"choices": [beta, beta - 0.05]}},
          "sampler": {"type": "grid"}, "objectives": [{"path": "workspace.volume_mm3.convex_hull"},
                                                       {"path": "stiffness.tip_N_mm"}],
          "workspace_samples": 256}
    out = tmp_path / "o"
    assert main(["explore", _write(tmp_path, s1), "-o", str(out), "--workers", "0", "-q"]) == 0
    from cppr_fab.app.explore_results import read_rows

    rows = read_rows(out / "results.parquet")
    assert sorted(r["var.segments[1].target.beta"] for r in rows) == sorted([beta, beta - 0.05])
    own = [r for r in rows if r["hash"] == design_hash(robot)]
    assert len(own) == 1 and own[0]["status"] in ("pass", "warn")
    assert all(r["obj.stiffness.tip_N_mm"] > 0 for r in rows)  # asked for: computed for every robot
    # the innermost bore, independently from the file: the last segment's inner tube
    inner = robot["segments"][-1]["inner_tube"]
    assert own[0]["obj.tubes_stock.inner.lumen_mm"] == pytest.approx(inner["od"] - 2 * inner["wall"], abs=1e-12)
    front = sorted((out / "pareto").glob("*.json"))
    assert front and all("segments" in json.loads(p.read_text()) for p in front)
    assert main(["check", str(front[0]), "--problems"]) == 0
    bad = {**s1, "variables": {"target.beta": {"range": [0.4, 0.6]}}}
    assert main(["explore", _write(tmp_path, bad), "-o", str(tmp_path / "b"), "--workers", "0"]) == 2
    assert not (tmp_path / "b").exists()


@pytest.mark.parametrize("argv, field", [(["--workers", "-1"], "--workers"), (["--batch", "0"], "--batch"),
                                         (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "--workers")])
def test_bad_options_exit_2_naming_them_and_write_nothing(argv, field, tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["explore", _write(tmp_path, space()), "-o", str(out), *argv]) == 2
    assert field in capsys.readouterr().err and not out.exists()


def test_a_target_region_box_is_a_grid_of_points_and_coverage_is_a_share_of_them(tmp_path):
    s = parse_space(space(target_region={"box": {"min": [-30, -30, 40], "max": [30, 30, 70], "steps": 4},
                                         "tolerance_mm": 3.0},
                          objectives=[{"path": "workspace.target_coverage"}]))
    assert len(s.region.points) == 4 ** 3 and (-30.0, -30.0, 40.0) in s.region.points
    cov = evaluate(s.base, {}, s.region, 256)["objectives"]["workspace.target_coverage"]
    # independently: the tip path of a separate, denser sweep turned into a 3-D point cloud, and
    # each box point's distance to its nearest cloud point (never below the true distance; above it
    # by at most half the cloud's spacing, < 0.3 mm here: 0.26 mm between θ samples at 30 mm radius)
    from scipy.spatial import cKDTree

    from cppr_fab.app.explore_eval import _planar_tip_path
    from cppr_fab.checks import actuation_range
    from cppr_fab.app.design_file import parse_design
    from cppr_fab.model.design import resolve
    from cppr_fab.model.robot import robot_from_resolved

    r = resolve(parse_design(s.base))
    path = _planar_tip_path(robot_from_resolved(r), np.linspace(*actuation_range(r), 601))
    th = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    cloud = np.stack([np.outer(path[:, 0], np.cos(th)), np.outer(path[:, 0], np.sin(th)),
                      np.repeat(path[:, 1:2], th.size, axis=1)], axis=-1).reshape(-1, 3)
    d, _ = cKDTree(cloud).query(np.asarray(s.region.points))
    surely_in, surely_out = int(np.sum(d <= 3.0)), int(np.sum(d > 3.3))
    assert surely_in + surely_out >= 60  # few points within the cloud's error of the tolerance
    assert surely_in <= round(cov * 64) <= 64 - surely_out and 0 < cov < 1


# --------------------------------------------------------------------------- costly objectives


def test_laser_time_and_tip_stiffness_are_what_build_reports_and_only_computed_when_asked(tmp_path):
    from cppr_fab.app.explore_eval import COSTLY, groups

    assert main(["build", "--no-step", str(ROOT / "templates" / "table1_nitinol.json"), "-o", str(tmp_path), "-q",
                 "--no-figures"]) == 0
    report = json.loads((tmp_path / "table1_nitinol" / "report.json").read_text())
    asked = ["laser.beam_on_time_s", "stiffness.tip_N_mm", "stiffness.tip_design_N_mm", "workspace.volume_mm3.voxel"]
    got = evaluate(TABLE1, {}, workspace_samples=4096, costly=groups(asked))["objectives"]  # the build's samples
    laser = report["laser"]["tubes"]
    for t in ("outer", "inner"):  # the same numbers the build wrote (JSON keeps a float's every bit)
        assert got[f"laser.tubes.{t}.beam_on_time_s"] == laser[t]["beam_on_time_s"] > 0
    assert got["laser.beam_on_time_s"] == laser["outer"]["beam_on_time_s"] + laser["inner"]["beam_on_time_s"]
    at = report["stiffness"]["at"]
    assert [a["q_mm"] for a in at] == [0.0, report["q_design"]]
    assert got["stiffness.tip_N_mm"] == min(at[0]["principal_stiffness_N_mm"]) > 0
    assert got["stiffness.tip_design_N_mm"] == min(at[1]["principal_stiffness_N_mm"]) > 0
    volume = report["workspace"]["volume_mm3"]
    assert (got["workspace.volume_mm3.voxel"], got["workspace.volume_mm3.convex_hull"]) == (
        volume["voxel"], volume["convex_hull"])
    assert got["stiffness.capacity_N"] is None  # its group was not asked for: not computed
    plain = evaluate(TABLE1, {}, workspace_samples=4096)["objectives"]
    assert all(plain[p] is None for p in COSTLY)
    assert {k: v for k, v in plain.items() if k not in COSTLY} == {k: v for k, v in got.items() if k not in COSTLY}


def test_the_capacity_objectives_are_the_stiffness_commands_smallest(tmp_path, capsys):
    from cppr_fab.app.explore_eval import groups
    from helpers import uniform_design

    d = uniform_design(2, section="square")  # two notches: the cheapest capacity searches (~2 s each way)
    f = tmp_path / "d.json"
    f.write_text(json.dumps(d))
    assert main(["stiffness", str(f), "--q", "0", "--json"]) == 0
    caps = json.loads(capsys.readouterr().out)["capacity"]
    assert len(caps) == 6
    got = evaluate(d, {}, workspace_samples=256, costly=groups(["stiffness.capacity_N"]))["objectives"]
    assert got["stiffness.capacity_N"] == min(c["fail_N"] for c in caps if c["fail_N"] is not None)
    assert got["stiffness.capacity_warn_N"] == min(c["warn_N"] for c in caps if c["warn_N"] is not None)
    assert got["stiffness.tip_N_mm"] is None and got["laser.beam_on_time_s"] is None


def test_a_robots_tip_stiffness_is_the_softest_of_the_builds_samples_by_the_stiffness_command(tmp_path, capsys):
    from cppr_fab.app.explore_eval import robot_tip_stiffness
    from cppr_fab.app.robot_file import parse_robot
    from cppr_fab.model.robot import resolve_robot
    from cppr_fab.model.workspace import workspace

    robot = template("sec5_two_segment_nitinol")
    rr = resolve_robot(parse_robot(robot))
    ws = workspace(rr, samples=256)
    got = robot_tip_stiffness(rr, ws)  # what evaluate gives a robot (wired: the robot space test's column)
    # the robot build's 16 joint sets, evenly through the workspace's sample sequence
    # (checks.stiffness.ROBOT_SAMPLES), handed to `cppr-fab stiffness --joints` as a joints file
    j = ws.joints
    idx = np.unique(np.linspace(0, j.z0.shape[0] - 1, 16).round().astype(int))
    sets = [{"z0_mm": float(j.z0[i]), "segments": [{"q_mm": float(j.q[i][k]), "theta_deg": math.degrees(j.theta[i][k])}
                                                   for k in range(rr.m)]} for i in idx]
    (tmp_path / "r.json").write_text(json.dumps(robot))
    (tmp_path / "j.json").write_text(json.dumps(sets))
    assert main(["stiffness", str(tmp_path / "r.json"), "--joints", str(tmp_path / "j.json"), "--json", "--no-capacity"]) == 0
    softest = min(r["principal_stiffness_N_mm"][0] for r in json.loads(capsys.readouterr().out)["results"])
    # θ goes through degrees in the joints file: a few ulps of the angle, far below 1e-9 of the stiffness
    assert got == pytest.approx(softest, rel=1e-9) and softest > 0


# --------------------------------------------------------------------------- constraints


BAD_CONSTRAINTS = {
    "unknown path": ([{"path": "workspace.reach", "min": 1.0}], "constraints[0].path"),
    "min above max": ([{"path": "workspace.reach_mm", "min": 20.0, "max": 10.0}], "constraints[0].min"),
    "no bound": ([{"path": "workspace.reach_mm"}], "constraints[0]"),
    "NaN bound": ([{"path": "workspace.reach_mm", "max": float("nan")}], "constraints[0].max"),
    "infinite bound": ([{"path": "q_design", "min": 1.0}, {"path": "workspace.reach_mm", "min": float("-inf")}],
                       "constraints[1].min"),
    "unknown key": ([{"path": "workspace.reach_mm", "min": 1.0, "above": 2.0}], "constraints[0].above"),
    "repeated path": ([{"path": "q_design", "min": 1.0}, {"path": "q_design", "max": 9.0}], "constraints[1].path"),
    "needs a region": ([{"path": "workspace.target_coverage", "min": 0.5}], "constraints[0].path"),
}


@pytest.mark.parametrize("case", list(BAD_CONSTRAINTS))
def test_a_bad_constraint_exits_2_naming_it_and_writes_nothing(case, tmp_path, capsys):
    cons, field = BAD_CONSTRAINTS[case]
    out = tmp_path / "out"
    assert main(["explore", _write(tmp_path, space(constraints=cons)), "-o", str(out), "--workers", "0"]) == 2
    err = capsys.readouterr().err
    assert f": {field}:" in err, err
    assert not out.exists()


REACH_MIN = 13.0  # mm: between the reaches of c = 3.125 and 3.25 (12.6 ... 13.8 mm over c = 3.0 ... 3.5)


def _constrained(steps: int) -> dict:
    # the reach grows with c and is minimised: without the constraint the front would be c = 3.0,
    # with it the smallest c that reaches 13 mm; the laser constraint always holds and must bring
    # its costly group in
    return space(variables={"notches.c": {"range": [3.0, 3.5], "steps": steps}},
                 objectives=[{"path": "workspace.reach_mm", "goal": "min"}, {"path": "q_range.peak_strain"}],
                 constraints=[{"path": "workspace.reach_mm", "min": REACH_MIN},
                              {"path": "laser.beam_on_time_s", "max": 1e6}])


@pytest.fixture(scope="module")
def resumed_constrained_run(tmp_path_factory):
    """A 3-candidate run, resumed as a 5-candidate one (three rows read back, two evaluated)."""
    tmp = tmp_path_factory.mktemp("constrained")
    out = tmp / "o"
    assert main(["explore", _write(tmp, _constrained(3)), "-o", str(out), "--workers", "0", "-q"]) == 0
    first = sorted(p.stem for p in (out / "pareto").glob("*.json"))
    assert main(["explore", _write(tmp, _constrained(5)), "-o", str(out), "--workers", "0", "-q", "--resume"]) == 0
    return out, first


def test_a_constraint_leaves_exactly_the_feasible_candidates_on_the_front(resumed_constrained_run):
    from cppr_fab.app.explore_results import read_rows

    out, first = resumed_constrained_run
    rows = read_rows(out / "results.parquet")
    assert sorted(r["var.notches.c"] for r in rows) == [3.0, 3.125, 3.25, 3.375, 3.5]
    for r in rows:  # the columns: each constraint's verdict on the row's own value, and their conjunction
        assert r["obj.laser.beam_on_time_s"] > 0  # a constraint's costly group is computed
        assert r["con.workspace.reach_mm"] == (r["obj.workspace.reach_mm"] >= REACH_MIN)
        assert r["con.laser.beam_on_time_s"] is True
        assert r["feasible"] == (r["status"] in ("pass", "warn") and r["obj.workspace.reach_mm"] >= REACH_MIN)
    keep = {r["name"] for r in rows if r["status"] in ("pass", "warn") and r["obj.workspace.reach_mm"] >= REACH_MIN}
    cut = {r["name"] for r in rows} - keep
    # the known part of the grid removed: c = 3.0 and 3.125 reach less than 13.2 mm, c >= 3.25 more
    assert len(keep) == 3 and len(cut) == 2

    def front(names):  # brute force: the non-dominated of ``names``, equal vectors the lowest hash
        vec = {r["name"]: (-r["obj.workspace.reach_mm"], -r["obj.q_range.peak_strain"]) for r in rows if r["name"] in names}
        return {n for n, v in vec.items()
                if not any(all(a >= b for a, b in zip(w, v)) and (w != v or m < n) for m, w in vec.items())}
    got = sorted(p.stem for p in (out / "pareto").glob("*.json"))
    assert got == sorted(front(keep)) and len(got) == 1
    assert front(keep | cut) != front(keep)  # the constraint did move the front
    assert len(first) == 1 and first[0] in keep  # the 3-candidate run's front: c = 3.25
    md = (out / "explore.md").read_text()
    assert f"2 evaluated in this run" in md and "Feasible (every check passes or warns, every constraint holds): " \
        f"3 of 5; infeasible 2: `workspace.reach_mm ≥ {REACH_MIN:g}` broken × 2." in md


def test_nsga2_tells_each_constraints_violation_and_is_seeded():
    strain_max = 0.01  # the fake strain (c - 3.2)²: feasible for c in [3.1, 3.3]

    def run(seed):
        s = parse_space(space(sampler={"type": "nsga2", "trials": 24, "population": 6, "seed": seed},
                              variables={"notches.c": {"range": [3.0, 3.5]}},
                              objectives=[{"path": "workspace.reach_mm"}, {"path": "q_range.peak_strain"}],
                              constraints=[{"path": "q_range.peak_strain", "max": strain_max}]))
        study = samplers.nsga2_study(s)
        while len(study.trials) < 24:
            for trial, values in [samplers.ask(study, s) for _ in range(6)]:
                samplers.tell(study, s, trial, _fake_row(values))
        return study.trials
    a, b = run(5), run(5)
    assert [t.params for t in a] == [t.params for t in b] and [t.params for t in run(6)] != [t.params for t in a]
    for t in a:  # the violation recomputed here: relative excess over the bound, 0 inside it
        x = t.params["notches.c"]
        want = max(0.0, ((x - 3.2) ** 2 - strain_max) / strain_max)
        assert t.constraints["q_range.peak_strain"] == pytest.approx(want, rel=1e-12, abs=1e-15)
        assert t.constraints["failed_checks"] == (1.0 if x > 3.45 else 0.0)


def test_nsga2_steers_away_from_what_the_constraints_forbid():
    # minimise an analytic reach = c (and area = base length) under a bound reach >= 3.3: unconstrained,
    # most of the last three generations lie below 3.3; told the violations, most keep to the bound
    # (seeded, so these shares are fixed; over seeds 0-5 they were 0.11-0.28 against 0.50-0.83)
    def late_feasible_share(constraints):
        s = parse_space(space(sampler={"type": "nsga2", "trials": 60, "population": 6, "seed": 2},
                              variables={"notches.c": {"range": [3.0, 3.5]}, "base_length": {"range": [6.0, 14.0]}},
                              objectives=[{"path": "workspace.reach_mm", "goal": "min"},
                                          {"path": "workspace.area_mm2", "goal": "min"}], constraints=constraints))
        study = samplers.nsga2_study(s)
        while len(study.trials) < 60:
            for trial, v in [samplers.ask(study, s) for _ in range(6)]:
                samplers.tell(study, s, trial, {"objectives": {"workspace.reach_mm": v["notches.c"],
                                                               "workspace.area_mm2": v["base_length"]}, "failed": []})
        return float(np.mean([t.params["notches.c"] >= 3.3 for t in study.trials[-18:]]))
    free, bound = late_feasible_share([]), late_feasible_share([{"path": "workspace.reach_mm", "min": 3.3}])
    assert bound >= 0.5 and free <= 0.3, (bound, free)
