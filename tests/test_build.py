"""`cppr-fab build` and `cppr-fab check` end to end: files, report.json, atomicity, exit codes."""

from __future__ import annotations

import copy
import json

import jsonschema
import numpy as np
import pytest

from cppr_fab.app.cli import main
from helpers import ROOT, TEMPLATES, no_children_left, output_entries, template


def _write(tmp_path, data, name="design.json"):
    f = tmp_path / name
    f.write_text(json.dumps(data))
    return f


def _snapshot(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _earlier_build(tmp_path, data):
    """Build ``data`` into tmp_path/out: (design file, out folder, snapshot of the build's files)."""
    f = _write(tmp_path, data)
    out = tmp_path / "out"
    assert main(["build", "--no-step", str(f), "-o", str(out), "-q"]) == 0
    return f, out, _snapshot(out / data["name"])


@pytest.fixture(scope="module")
def table1_build(tmp_path_factory):
    out = tmp_path_factory.mktemp("out")
    assert main(["build", "--no-step", str(ROOT / "templates" / "table1_nitinol.json"), "-o", str(out), "-q"]) == 0
    return out / "table1_nitinol"


def test_laser_build_writes_every_file_and_lists_them(table1_build):
    names = sorted(p.name for p in table1_build.iterdir())
    expected = {"outer.stl", "inner.stl", "assembly.3mf", "design.resolved.json", "report.json", "report.md",
                "outer.dxf", "inner.dxf", "outer.nc", "inner.nc"}
    assert expected <= set(names)
    report = json.loads((table1_build / "report.json").read_text())
    assert report["files"] == names  # the report lists exactly what is in the folder
    # no staging left: only the link, its version folder and the lock
    assert sorted(p.name for p in table1_build.parent.iterdir()) == output_entries(table1_build.parent, "table1_nitinol")


def test_report_json_validates_and_agrees_with_the_model(table1_build):
    report = json.loads((table1_build / "report.json").read_text())
    schema = json.loads((ROOT / "cppr_fab" / "schema" / "report.schema.json").read_text())
    jsonschema.Draft202012Validator(schema).validate(report)
    rows = report["notches"]
    # notch positions: z_j = base_length + Σ_{k<j}(h_k + c), recomputed from the template's table
    t = template("table1_nitinol")
    h = [r["h"] for r in t["notches"]["rows"]]
    c = t["notches"]["c"]
    z = t["base_length"] + np.concatenate([[0.0], np.cumsum(np.array(h) + c)[:-1]])
    np.testing.assert_allclose([r["z_base"] for r in rows], z, rtol=0, atol=1e-12)
    for r in rows:
        assert r["d"] == pytest.approx(r["gamma_inner"] - r["gamma_outer"], abs=1e-15)
        assert r["I_outer"] > 0 and r["I_inner"] > 0
    assert max(r["strain_design"] for r in rows) == pytest.approx(0.02, rel=1e-9)
    assert report["q_design"] == pytest.approx(4.0, abs=0.1)
    for tube in ("outer", "inner"):
        assert report["tubes"][tube]["watertight"] is True
        assert report["tubes"][tube]["volume_mm3"] > 0
    assert report["laser"]["tubes"]["outer"]["notches"][0]["index"] == 1
    assert "flat_to_radial" in report["laser"]


def test_resolved_design_is_a_valid_design_that_builds_the_same(table1_build, tmp_path):
    resolved = table1_build / "design.resolved.json"
    assert main(["build", "--no-step", str(resolved), "-o", str(tmp_path), "-q"]) == 0
    again = tmp_path / "table1_nitinol"
    for name in ("outer.stl", "inner.stl", "assembly.3mf", "outer.nc", "outer.dxf"):
        assert (again / name).read_bytes() == (table1_build / name).read_bytes(), name


def test_same_design_gives_byte_identical_folders(table1_build, tmp_path):
    assert main(["build", "--no-step", str(ROOT / "templates" / "table1_nitinol.json"), "-o", str(tmp_path), "-q"]) == 0
    assert _snapshot(tmp_path / "table1_nitinol") == _snapshot(table1_build)


def test_infeasible_geometry_exits_2_and_keeps_the_earlier_build(tmp_path, capsys):
    data = template("design6_square_s_shape")
    _, out, before = _earlier_build(tmp_path, data)
    bad = copy.deepcopy(data)
    bad["ridges"] = {"length": 50.0}  # longer than every rigid part
    assert main(["build", str(_write(tmp_path, bad)), "-o", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert "ridges.length" in err and "notch" in err
    assert _snapshot(out / data["name"]) == before
    assert sorted(p.name for p in out.iterdir()) == output_entries(out, data["name"])


def test_a_failure_while_writing_leaves_the_earlier_build_untouched(tmp_path, monkeypatch):
    data = template("design3_hexagon_arc160")
    f, out, before = _earlier_build(tmp_path, data)

    import cppr_fab.fabrication.threemf as threemf

    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(threemf, "threemf_bytes", boom)
    with pytest.raises(RuntimeError, match="disk full"):
        main(["build", str(f), "-o", str(out), "-q"])
    assert _snapshot(out / data["name"]) == before
    assert sorted(p.name for p in out.iterdir()) == output_entries(out, data["name"])  # staging folder removed


def test_a_failing_check_exits_1_but_writes_the_files(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("CPPR_FAB_PROGRESS", "1")  # progress through a pipe (capsys is not a terminal)
    data = template("design3_hexagon_arc160")
    data["inner_tube"]["od"] = 6.54  # Table II's own inner tube: it spins in the bore (C102 fails)
    f = _write(tmp_path, data)
    out = tmp_path / "out"
    assert main(["build", "--no-step", str(f), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert "FAIL C102 clearance.rotation" in err
    assert "[1/6]" in err and "[6/6]" in err  # progress shown without -q (and asked for)
    report = json.loads((out / data["name"] / "report.json").read_text())
    assert any(c["code"] == "C102" and c["status"] == "fail" for c in report["checks"])
    assert main(["check", str(f)]) == 1
    assert "FAIL C102" in capsys.readouterr().out


@pytest.mark.parametrize("name", ["nitinol_radial_s_curve", "table1_nitinol"])
def test_laser_templates_build_with_their_laser_files(name, tmp_path):
    assert main(["build", "--no-step", str(ROOT / "templates" / f"{name}.json"), "-o", str(tmp_path), "-q", "--r12"]) == 0
    folder = tmp_path / name
    report = json.loads((folder / "report.json").read_text())
    for tube in ("outer", "inner"):
        for ext in ("dxf", "r12.dxf", "nc"):
            assert (folder / f"{tube}.{ext}").stat().st_size > 0
        nc = (folder / f"{tube}.nc").read_text()
        laser_on = [ln for ln in nc.splitlines() if ln.startswith("M3 ")]
        assert len(laser_on) == len(report["notches"]) + len(report["laser"]["tubes"][tube]["marks"])
    assert "## Laser job" in (folder / "report.md").read_text()


def test_quiet_build_prints_no_progress(tmp_path, capsys):
    assert main(["build", "--no-step", str(ROOT / "templates" / "design1_square_base_first.json"), "-o", str(tmp_path), "-q"]) == 0
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("path", TEMPLATES, ids=[p.stem for p in TEMPLATES])
def test_every_template_passes_check_and_writes_nothing(path, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["check", str(path), "--json"]) == 0
    results = json.loads(capsys.readouterr().out)
    assert results and all(r["status"] in ("pass", "warn") for r in results)
    assert list(tmp_path.iterdir()) == []


def test_byte_identical_across_processes_and_hash_seeds(tmp_path):
    """Set and dict orders inside libraries follow PYTHONHASHSEED; the files must not."""
    import os
    import subprocess
    import sys

    snaps = []
    for seed in ("1", "4"):
        out = tmp_path / f"seed{seed}"
        env = {**os.environ, "PYTHONHASHSEED": seed}
        subprocess.run([sys.executable, "-m", "cppr_fab", "build", "--no-step", str(ROOT / "templates" / "table1_nitinol.json"),
                        "-o", str(out), "-q", "--r12"], check=True, env=env, capture_output=True)
        snaps.append(_snapshot(out / "table1_nitinol"))
    assert snaps[0].keys() == snaps[1].keys()
    assert [k for k in snaps[0] if snaps[0][k] != snaps[1][k]] == []


def test_design_refuses_what_build_would_refuse(tmp_path, capsys):
    data = template("nitinol_radial_s_curve")
    data["fabrication"]["laser"] = {"kerf_mm": 3.0}  # wider than every notch
    out = tmp_path / "out"
    assert main(["design", str(_write(tmp_path, data)), "-o", str(out)]) == 2
    assert "fabrication.laser.kerf_mm" in capsys.readouterr().err
    assert not out.exists()


def test_outputs_get_ordinary_permissions(tmp_path):
    import os
    import stat

    old = os.umask(0o022)
    try:
        assert main(["design", str(ROOT / "templates" / "design1_square_base_first.json"), "-o", str(tmp_path)]) == 0
        assert main(["build", "--no-step", str(ROOT / "templates" / "design1_square_base_first.json"), "-o", str(tmp_path),
                     "-q"]) == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "design1_square_base_first.json").stat().st_mode) == 0o644
    assert stat.S_IMODE((tmp_path / "design1_square_base_first").stat().st_mode) == 0o755


def test_output_path_that_is_a_file_exits_2(tmp_path, capsys):
    blocker = tmp_path / "blocker"
    blocker.write_text("not a folder")
    assert main(["build", str(ROOT / "templates" / "design1_square_base_first.json"), "-o", str(blocker), "-q"]) == 2
    assert "blocker" in capsys.readouterr().err


def test_default_ridge_and_mark_lengths_fit_short_rigid_parts(tmp_path):
    from cppr_fab.model.design import resolve
    from cppr_fab.app.design_file import parse_design

    data = template("design3_hexagon_arc160")
    data["target"]["n"], data["target"]["beta"] = 30, 0.2  # c = 1 mm < the 1.5 mm default ridge
    r = resolve(parse_design(data))
    assert r.design.ridges.length == pytest.approx(0.5 * r.design.notches.c)
    assert main(["build", "--no-step", str(_write(tmp_path, data)), "-o", str(tmp_path / "out"), "-q"]) == 0
    # a length the file gives is kept, and reported when it does not fit
    data["ridges"] = {"length": 1.5}
    assert resolve(parse_design(data)).design.ridges.length == 1.5
    laser = template("nitinol_radial_s_curve")
    laser["target"]["n"], laser["target"]["beta"] = 40, 0.05  # c ≈ 0.07 mm
    d = resolve(parse_design(laser)).design
    s = d.fabrication.laser
    assert s["mark_length_mm"] + s["mark_gap_mm"] <= 0.8 * d.notches.c + 1e-9


def test_print_pose_rests_backbones_on_the_bed():
    import trimesh

    from cppr_fab.fabrication import meshes as geometry
    from cppr_fab.fabrication import placement
    from cppr_fab.model.design import resolve
    from cppr_fab.app.design_file import parse_design

    d = resolve(parse_design(template("design3_hexagon_arc160"))).design  # outer backbones −x, inner +x
    meshes = geometry.build_meshes(d)
    z0 = d.notches.z_bases(d.base_length)[3] + d.notches.rows[3].h / 2
    for tube, start in (("outer", 0.0), ("inner", -d.inner_extension)):
        flip = placement.backbones_down(d, tube)
        assert flip == (tube == "inner") and placement.bridging_notches(d, tube, flip) == []
        m = geometry.print_pose(getattr(meshes, tube), flip=flip)
        seg = trimesh.intersections.mesh_plane(m, plane_normal=[1, 0, 0], plane_origin=[z0 - start, 0, 0])
        # the notched section (backbone only) touches the bed: the backbone is down, not a bridge
        assert seg[..., 2].min() == pytest.approx(0.0, abs=1e-9), tube
    s_curve = resolve(parse_design(template("design6_square_s_shape"))).design
    assert placement.bridging_notches(s_curve, "outer", placement.backbones_down(s_curve, "outer"))  # S: some bridge


def test_report_records_the_fit_to_the_desired_curve():
    from cppr_fab.app.build import target_fit
    from cppr_fab.model.design import resolve
    from cppr_fab.app.design_file import parse_design

    fit = target_fit(resolve(parse_design(template("design3_hexagon_arc160"))))
    assert fit["tip_angle_desired_deg"] == pytest.approx(160.0, abs=1e-9)  # an arc's heading at L is its turning
    assert fit["max_position_error_share_of_length"] < 0.005
    assert len(fit["position_error_mm"]) == 11 and fit["position_error_mm"][0] == 0.0  # n + 1 samples
    # eq 15 matches positions, not headings: the 10-notch 160° arc ends about 4° short
    assert -6.0 < fit["tip_angle_error_deg"] < 0.0
    assert target_fit(resolve(parse_design(template("table1_nitinol")))) is None  # no desired curve


def test_a_failed_build_leaves_no_figure_process_behind(tmp_path, monkeypatch):
    import cppr_fab.fabrication.threemf as threemf

    monkeypatch.setattr(threemf, "threemf_bytes", lambda *a, **k: (_ for _ in ()).throw(RuntimeError("boom")))
    with pytest.raises(RuntimeError, match="boom"):
        main(["build", str(ROOT / "templates" / "design1_square_base_first.json"), "-o", str(tmp_path), "-q"])
    assert no_children_left()
    bad = template("design6_square_s_shape")
    bad["ridges"] = {"length": 50.0}
    assert main(["build", str(_write(tmp_path, bad)), "-o", str(tmp_path), "-q"]) == 2
    assert no_children_left()


def test_progress_counts_every_stage_of_a_laser_build(tmp_path, capsys, monkeypatch):
    """A laser build reads its files back (C611): one stage more than a print build, and the counter
    ends at its total ([7/6] was printed once)."""
    import re

    monkeypatch.setenv("CPPR_FAB_PROGRESS", "1")

    assert main(["build", "--no-step", str(ROOT / "templates" / "table1_nitinol.json"), "-o", str(tmp_path), "--no-figures"]) == 0
    stages = re.findall(r"^\[(\d+)/(\d+)\]", capsys.readouterr().err, re.M)
    assert stages and all(t == stages[0][1] for _, t in stages)
    assert [int(k) for k, _ in stages] == list(range(1, int(stages[0][1]) + 1))
