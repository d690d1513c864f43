"""``cppr-fab build --fea``: the FEA check in the build's report (issue 13).

Two cheap print designs with thick walls (OD 6 / wall 0.8 mm: a few seconds per cell): short notches
far apart (h = OD/4, c = 1.75 OD, shallow cuts — the corner of the paper's Fig. 5 where the model's
neutral axis is far from the FEA's, > 20 %), and one long notch with short rigid parts (h = 2 OD,
c = OD/4: the verification case where both agree within 2 %).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from cppr_fab.app.cli import main
from helpers import HAVE_FEA, ROBOT_TEMPLATES, needs_fea, output_entries, uniform_design

ROOT = Path(__file__).resolve().parents[1]



def _design(tmp: Path, name: str, *, h: float, c: float, g_o: float, g_i: float, n: int = 2) -> Path:
    d = uniform_design(n=n, h=h, c=c, g_o=g_o, g_i=g_i)
    d.update(name=name, material="colorfabb_ht", strain_design=0.02,
             outer_tube={"od": 6.0, "wall": 0.8}, inner_tube={"od": 4.2, "wall": 0.8})
    path = tmp / f"{name}.json"
    path.write_text(json.dumps(d))
    return path


def _build(tmp: Path, design: Path, *extra: str) -> tuple[int, Path]:
    out = tmp / "out"
    code = main(["build", "--no-step", str(design), "-o", str(out), "-q", "--no-figures", *extra])
    return code, out / design.stem


@pytest.fixture(scope="module")
def short_notches(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("fea_short")
    code, folder = _build(tmp, _design(tmp, "short_notches", h=1.5, c=10.5, g_o=1.8, g_i=1.3), "--fea",
                          "--fea-notches", "1")
    return code, folder


def test_without_the_extra_build_fea_says_what_to_install_and_writes_nothing(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, "skfem", None)  # import skfem → ImportError
    code, folder = _build(tmp_path, _design(tmp_path, "no_extra", h=1.5, c=10.5, g_o=1.8, g_i=1.3), "--fea")
    assert code == 2
    assert "pip install -e '.[fea]'" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("args,words", [(["--fea-notches", "1"], "--fea-notches needs --fea"),
                                         (["--fea", "--fea-notches", "3"], "1..2"),
                                         (["--fea", "--fea-notches", "x"], "1..2")])
def test_bad_fea_options_are_refused_before_anything_is_written(args, words, capsys, tmp_path):
    if "--fea" in args and not HAVE_FEA:
        pytest.skip("the fea extra is not installed")
    code, _ = _build(tmp_path, _design(tmp_path, "bad_options", h=1.5, c=10.5, g_o=1.8, g_i=1.3), *args)
    assert code == 2
    assert words in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


BAD_LISTS = ["0", "3", "-1", "x", "", " ", "1,", "1,,2", "1.0", "1_0", "+1", "1,1", "2, 1,2"]


def _no_meshes(monkeypatch):
    """Make building a mesh fail the test: a bad notch list must be refused before any mesh work."""
    from cppr_fab.fabrication import meshes

    def build_meshes(*_a, **_k):
        pytest.fail("a mesh was built for a build the bad --fea-notches refuses")

    monkeypatch.setattr(meshes, "build_meshes", build_meshes)


@needs_fea  # without the extra, 'build --fea' says what to install first (the test above)
@pytest.mark.parametrize("notches", BAD_LISTS)
def test_a_bad_fea_notch_list_exits_2_before_any_mesh_is_built(notches, monkeypatch, capsys, tmp_path):
    design = _design(tmp_path, "bad_list", h=1.5, c=10.5, g_o=1.8, g_i=1.3)
    _no_meshes(monkeypatch)
    code, _ = _build(tmp_path, design, "--fea", "--fea-notches", notches)
    assert code == 2
    err = capsys.readouterr().err
    assert "--fea-notches: " in err and "1..2 or 'all'" in err and repr(notches) in err, err
    assert err.startswith("cppr-fab: invalid option: ") and "invalid design" not in err, err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("notches", ["0", "11", "1,1", "a"])
def test_build_refuses_a_bad_notch_list_of_a_designed_target_before_any_mesh(notches, monkeypatch, tmp_path):
    """A target design's notch count is known only once it is designed: the list is checked then
    (through the library's build, which needs no FEA extra to refuse it)."""
    from cppr_fab.app.build import build
    from cppr_fab.app.design_file import load_design
    from cppr_fab.model.design import resolve
    from cppr_fab.model.errors import OptionError

    design = load_design(ROOT / "templates" / "design1_square_base_first.json")
    assert design.notches is None  # a target: designed by build
    n = resolve(design).design.notches.n  # independently: the designed notch count
    assert n == 10
    _no_meshes(monkeypatch)
    with pytest.raises(OptionError) as e:
        build(design, tmp_path / "out", figures=False, fea=notches, step=False)
    (problem,) = e.value.problems
    assert problem.field == "--fea-notches" and f"1..{n} or 'all'" in problem.message
    assert not (tmp_path / "out").exists()


def test_notch_lists_are_read_exactly():
    from cppr_fab.app.fea_check import notch_indices

    assert notch_indices("3, 1,2", 5, 0) == [0, 1, 2]  # sorted, 0-based, spaces allowed
    assert notch_indices(" all ", 3, 0) == [0, 1, 2]
    assert notch_indices(None, 5, 3) == [3]  # the benchmark notch
    for bad in BAD_LISTS:
        with pytest.raises(ValueError, match=r"1\.\.2 or 'all'"):
            notch_indices(bad, 2, 0)


def test_build_fea_refuses_a_multi_segment_design(capsys, tmp_path):
    code, _ = _build(tmp_path, ROBOT_TEMPLATES[0], "--fea")
    assert code == 2
    assert "--fea takes one tube pair" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@needs_fea
def test_build_fea_puts_the_check_in_report_json_and_md(short_notches):
    code, folder = short_notches
    assert code in (0, 1)  # warnings only, or an unrelated failed check: the files are written
    report = json.loads((folder / "report.json").read_text())
    schema = json.loads((ROOT / "cppr_fab" / "schema" / "report.schema.json").read_text())
    jsonschema.Draft202012Validator(schema).validate(report)
    fea = report["fea"]
    (row,) = fea["notches"]
    assert row["notch"] == 1
    for tube, key in (("outer", "gamma_outer"), ("inner", "gamma_inner")):
        t = row[tube]
        # the cell's model values are the report's own notch table's (an independent path: mechanics)
        assert t["default"]["gamma_model"] == pytest.approx(abs(report["notches"][0][key]), rel=1e-9)
        assert t["fine"]["dofs"] > t["default"]["dofs"]
        assert t["relative_difference"]["gamma_ends"] < 0.01
    # the tip with the model's values is the model's tip at q_design (simulate's path)
    assert main(["simulate", str(folder / "design.resolved.json"), f"--q={fea['q_mm']!r}", "--json"]) == 0
    md = (folder / "report.md").read_text()
    assert "## FEA check of the beam model" in md and "| 1 | outer |" in md and "the tip moves" in md
    assert np.hypot(fea["tip_fea"]["x_mm"] - fea["tip_model"]["x_mm"],
                    fea["tip_fea"]["z_mm"] - fea["tip_model"]["z_mm"]) == pytest.approx(fea["tip_shift_mm"])
    assert "report.json" in output_entries(folder.parent, folder.name) or (folder / "report.json").exists()


@needs_fea
def test_c508_warns_where_the_fea_neutral_axis_is_far_from_the_model(short_notches, capsys):
    _, folder = short_notches
    report = json.loads((folder / "report.json").read_text())
    t = report["fea"]["notches"][0]
    dev = max(abs(t[k]["default"]["gamma_ends"] / t[k]["default"]["gamma_model"] - 1) for k in ("outer", "inner"))
    assert dev > 0.05  # short notches, long rigid parts: the rigid parts bend (Fig. 5's worst corner)
    (c508,) = [c for c in report["checks"] if c["code"] == "C508"]
    assert c508["status"] == "warn" and c508["notch"] == 1
    assert c508["value"] == pytest.approx(dev, rel=1e-9)
    assert "C508" in (folder / "report.md").read_text()


@needs_fea
def test_c508_passes_on_a_long_notch(tmp_path):
    """h = 2·OD with c = OD/4: the beam model's γ̄ holds (the verification case), C508 passes."""
    code, folder = _build(tmp_path, _design(tmp_path, "long_notch", h=12.0, c=1.5, g_o=3.6, g_i=2.6, n=1), "--fea")
    report = json.loads((folder / "report.json").read_text())
    (c508,) = [c for c in report["checks"] if c["code"] == "C508"]
    assert c508["status"] == "pass" and c508["value"] < 0.05
