"""Defaults a user expects (issue 12, item 10): format and inner_extension may be omitted; --r12 on a
print design says it does nothing."""

from __future__ import annotations

import copy

import pytest

from cppr_fab.app.cli import main
from cppr_fab.app.design_file import design_dict, dumps, parse_design
from cppr_fab.model.errors import DesignError
from helpers import uniform_design


def test_format_may_be_omitted_and_means_the_current_format():
    data = uniform_design()
    bare = copy.deepcopy(data)
    del bare["format"]
    assert parse_design(bare) == parse_design(data)
    assert design_dict(parse_design(bare))["format"] == 1  # written out explicitly


def test_a_wrong_format_is_still_refused():
    data = uniform_design()
    data["format"] = 2
    with pytest.raises(DesignError, match=r"format"):
        parse_design(data)


def test_inner_extension_defaults_to_flush_bases():
    data = uniform_design()
    del data["inner_extension"]
    d = parse_design(data)
    assert d.inner_extension == 0.0
    assert d.inner_length == d.outer_length  # tips flush, bases flush
    assert parse_design(copy.deepcopy(uniform_design())).inner_extension == 10.0  # a given value is kept


def _print_design(tmp_path):
    data = uniform_design(2, section="square")
    path = tmp_path / "print.json"
    path.write_text(dumps(parse_design(data)))
    return path


def test_r12_on_a_print_design_says_it_does_nothing(tmp_path, capsys):
    path = _print_design(tmp_path)
    plain = main(["build", "--no-step", str(path), "--out", str(tmp_path / "a"), "--no-figures"])
    assert "--r12" not in capsys.readouterr().err
    r12 = main(["build", "--no-step", str(path), "--out", str(tmp_path / "b"), "--no-figures", "--r12"])
    err = capsys.readouterr().err
    assert r12 == plain  # exit code unchanged
    notes = [ln for ln in err.splitlines() if "--r12" in ln]
    assert notes == ["note: --r12 does nothing for a print design (it adds R12 DXF flat patterns to laser builds)"]
    assert not list((tmp_path / "b").rglob("*.dxf"))
