"""``simulate --joints`` files (issue 19 item 6, issue 18 item 12): hostile JSON, CSV and .npy files are
refused with exit 2, a message naming the file and the set's field, and nothing printed; the batch
formats give the same numbers as the JSON document; the fixed-decimal writer agrees with Python's
formatting; robot segments with neither or both of notches and target are named (issue 19 item 8)."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cppr_fab.app import joints_file
from cppr_fab.app.cli import main
from cppr_fab.app.input_files import MAX_LISTED
from cppr_fab.app.joint_batch import fixed
from cppr_fab.app.robot_file import load_robot
from cppr_fab.model.mechanics import notch_pairs
from cppr_fab.model.robot import resolve_robot
from helpers import ROOT, template

SEC5 = ROOT / "templates" / "sec5_two_segment_nitinol.json"
HEADER = "z0_mm,q1_mm,theta1_deg,q2_mm,theta2_deg"


@pytest.fixture(scope="module")
def pull() -> list[float]:
    """Each segment's pull limit Σh, mm, from the notch tables."""
    rr = resolve_robot(load_robot(SEC5))
    return [float(np.sum(notch_pairs(s.design).h)) for s in rr.segments]


def _json(z0=0.0, q1=0.0, th1=0.0, q2=0.0) -> bytes:
    return json.dumps([{"z0_mm": 1.0, "segments": [{"q_mm": 0.5}, {"q_mm": 0.0}]},
                       {"z0_mm": z0, "segments": [{"q_mm": q1, "theta_deg": th1}, {"q_mm": q2}]}]).encode()


def _csv(*rows: str, header: str = HEADER) -> bytes:
    return (header + "\n" + "".join(r + "\n" for r in rows)).encode()


def _npy(a) -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.asarray(a), allow_pickle=True)
    return buf.getvalue()


# (id, file name, bytes (or a function of the pull limits), what the message must name)
CASES = [
    ("json-z0-1e300", "j.json", _json(z0=1e300), "joints[1].z0_mm: must be a finite z0 within ±1000 mm"),
    ("json-z0-minus-1e6", "j.json", _json(z0=-1e6), "joints[1].z0_mm"),
    ("json-q-minus-1e300", "j.json", _json(q1=-1e300), "joints[1].segments[0].q_mm"),
    ("json-q-1e300", "j.json", _json(q2=1e300), "joints[1].segments[1].q_mm"),
    ("json-q-minus-1e6", "j.json", _json(q1=-1e6), "joints[1].segments[0].q_mm"),
    ("json-q-at-pull-limit", "j.json", lambda p: _json(q2=p[1]), "joints[1].segments[1].q_mm: must be a finite q in"),
    ("json-theta-1e300", "j.json", _json(th1=1e300), "joints[1].segments[0].theta_deg"),
    ("json-theta-minus-1e6", "j.json", _json(th1=-1e6), "joints[1].segments[0].theta_deg"),
    ("json-nan", "j.json", b'[{"segments": [{"q_mm": NaN}, {"q_mm": 0}]}]', "joints[0].segments[0].q_mm"),
    ("json-string", "j.json", b'[{"segments": [{"q_mm": "1"}, {"q_mm": 0}]}]', "joints[0].segments[0].q_mm"),
    ("json-one-segment", "j.json", b'[{"segments": [{"q_mm": 0}]}]', "joints[0].segments: the robot has 2"),
    ("json-empty", "j.json", b"", "joints file {path}: not valid JSON"),
    ("json-not-json", "j.json", b"z0 = 1\n", "joints file {path}: not valid JSON"),
    ("json-empty-list", "j.json", b"[]", "expected a non-empty list"),
    ("json-utf16", "j.json", "[]".encode("utf-16"), "joints file {path}: not UTF-8 text"),
    ("json-over-1-MiB", "j.json", b"[" + b'{"segments": [{"q_mm": 0}, {"q_mm": 0}]},' * 30_000 + b"{}]",
     "joints file {path}: larger than the 1024 KiB limit for joints files"),
    ("wrong-suffix", "j.txt", b"[]", "joints file {path}: must end in .json, .csv or .npy"),
    ("csv-inf", "j.csv", _csv("0,0,0,inf,0"), "line 2, field 4: must be an ASCII decimal number"),
    ("csv-fullwidth", "j.csv", _csv("0,１,0,0,0"), "line 2, field 2"),
    ("csv-underscore", "j.csv", _csv("0,0,0,0,1_0"), "line 2, field 5"),
    ("csv-blank-line", "j.csv", _csv("0,0,0,0,0", "", "0,0,0,0,0"), "line 3: is blank"),
    ("csv-short-line", "j.csv", _csv("0,0,0,0"), "line 2: has 4 fields, the header 5"),
    ("csv-q-beyond", "j.csv", _csv("0,0,0,0,0", "0,0,0,-1e6,0"), "line 3, column q2_mm"),
    ("csv-theta-beyond", "j.csv", _csv("0,0,400,0,0"), "line 2, column theta1_deg"),
    ("csv-z0-beyond", "j.csv", _csv("1e300,0,0,0,0"), "line 2, column z0_mm"),
    ("csv-missing-column", "j.csv", _csv("0,0,0", header="z0_mm,q1_mm,theta1_deg"), "line 1 (header): must name"),
    ("csv-unknown-column", "j.csv", _csv("0,0,0", header="q1_mm,q2_mm,q3_mm"), "unknown 'q3_mm'"),
    ("csv-no-header", "j.csv", b"", "line 1 (header)"),
    ("csv-header-only", "j.csv", _csv(), "has no joint sets"),
    ("csv-utf16", "j.csv", _csv("0,0,0,0,0").decode().encode("utf-16"), "is not UTF-8 text: byte 0"),
    ("csv-binary", "j.csv", b"\x89PNG\r\n\x1a\n" + bytes(range(256)), "is not UTF-8 text: byte 0"),
    ("npy-wrong-shape", "j.npy", _npy(np.zeros((3, 4))), "must be an (m, 5) array"),
    ("npy-pickle", "j.npy", _npy(np.array([[1, 2, 3, 4, 5]], dtype=object)), "must hold real numbers"),
    ("npy-complex", "j.npy", _npy(np.zeros((1, 5), complex)), "must hold real numbers"),
    ("npy-nan", "j.npy", _npy(np.array([[0, 0, 0, np.nan, 0.0]])), "row 0, column q2_mm"),
    ("npy-theta-beyond", "j.npy", _npy(np.array([[0, 0, 0, 0, 0], [0, 0, -1e6, 0, 0.0]])), "row 1, column theta1_deg"),
    ("npy-truncated", "j.npy", _npy(np.zeros((100, 5)))[:-80], "cannot be read as a .npy array"),
    ("npy-not-npy", "j.npy", b"z0_mm,q1_mm\n", "is not a .npy array file"),
]


@pytest.mark.parametrize("name,data,needle", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
@pytest.mark.parametrize("as_json", [False, True], ids=["table", "json"])
def test_hostile_joints_file_exits_2_naming_file_and_field(name, data, needle, as_json, pull, tmp_path, capsys):
    path = tmp_path / name
    path.write_bytes(data(pull) if callable(data) else data)
    assert main(["simulate", str(SEC5), "--joints", str(path)] + (["--json"] if as_json else [])) == 2
    captured = capsys.readouterr()
    assert needle.format(path=path) in captured.err and str(path) in captured.err, captured.err
    assert "invalid joints file" in captured.err and "Traceback" not in captured.err
    assert captured.out == ""  # nothing printed: every set is checked before any output


def test_twenty_problems_are_listed_and_the_rest_counted(tmp_path, capsys):
    path = tmp_path / "many.csv"
    path.write_bytes(_csv(*["0,0,0,1e6,0"] * 500))
    assert main(["simulate", str(SEC5), "--joints", str(path)]) == 2
    err = capsys.readouterr().err
    assert "invalid joints file: 500 problem(s)" in err and err.count("column q2_mm") == MAX_LISTED
    assert f"… and {500 - MAX_LISTED} more" in err


def test_more_sets_than_the_bound_are_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(joints_file, "MAX_SETS", 3)
    path = tmp_path / "four.csv"
    path.write_bytes(_csv(*["0,0,0,0,0"] * 4))
    assert main(["simulate", str(SEC5), "--joints", str(path)]) == 2
    assert "more than 3 joint sets" in capsys.readouterr().err


def test_a_directory_is_refused(tmp_path, capsys):
    d = tmp_path / "sets.csv"
    d.mkdir()
    assert main(["simulate", str(SEC5), "--joints", str(d)]) == 2
    assert f"joints file {d}: is a directory" in capsys.readouterr().err


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
@pytest.mark.parametrize("name", ["j.json", "j.csv", "j.npy"])
def test_a_fifo_is_refused_at_once(name, tmp_path):
    fifo = tmp_path / name
    os.mkfifo(fifo)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    # a reader that waited for a writer would hang: the timeout turns that into a failure
    r = subprocess.run([sys.executable, "-m", "cppr_fab", "simulate", str(SEC5), "--joints", str(fifo)],
                       capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 2 and f"joints file {fifo}: is a FIFO" in r.stderr and r.stdout == ""


def _sets(pull) -> np.ndarray:
    """Joint sets across the bounds: zero, inside the ranges, beyond them (flagged), near the pull limit."""
    rng = np.random.default_rng(3)
    a = np.column_stack([rng.uniform(-5, 25, 40), rng.uniform(-3, 3, 40), rng.uniform(-360, 360, 40),
                         rng.uniform(-5, 5, 40), rng.uniform(-360, 360, 40)])
    a[0] = 0.0
    a[1] = [999.0, -999.0, 360, 0.999 * pull[1], -360]
    return a


def test_csv_npy_and_json_give_the_same_numbers(pull, tmp_path, capsys):
    a = _sets(pull)
    (tmp_path / "s.npy").write_bytes(_npy(a))
    (tmp_path / "s.csv").write_bytes(_csv(*[",".join(repr(float(v)) for v in r) for r in a]))
    doc = [{"z0_mm": r[0], "segments": [{"q_mm": r[1], "theta_deg": r[2]}, {"q_mm": r[3], "theta_deg": r[4]}]}
           for r in a.tolist()]
    (tmp_path / "s.json").write_text(json.dumps(doc))
    assert main(["simulate", str(SEC5), "--joints", str(tmp_path / "s.json"), "--json"]) == 0
    ref = json.loads(capsys.readouterr().out)["results"]
    assert main(["simulate", str(SEC5), "--joints", str(tmp_path / "s.csv")]) == 0
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert main(["simulate", str(SEC5), "--joints", str(tmp_path / "s.npy"), "--json"]) == 0
    lines = [json.loads(ln) for ln in capsys.readouterr().out.splitlines()]
    assert len(rows) == len(lines) == len(ref) == len(a)
    rr = resolve_robot(load_robot(SEC5))
    for i, (row, line, r) in enumerate(zip(rows, lines, ref)):
        assert int(row["set"]) == line["set"] == i
        # the batch formats carry 6 decimals of mm and N and 9 of directions and strains: half a unit
        # of the last decimal, plus the double rounding of a value already rounded in the JSON text
        tip = [float(row[f"tip_{c}_mm"]) for c in "xyz"]
        assert tip == pytest.approx(r["tip_mm"], abs=5.1e-7) and line["tip_mm"] == tip
        direction = [float(row[f"tip_d{c}"]) for c in "xyz"]
        assert direction == pytest.approx(r["tip_direction"], abs=5.1e-10)
        for k in range(2):
            tau = r["segments"][k]["tau_N"]  # up to 2e4 N near the pull limit: 6 decimals still exact
            assert float(row[f"tau{k + 1}_N"]) == pytest.approx(tau, abs=5.1e-7)
            assert float(row[f"peak_strain{k + 1}"]) == pytest.approx(r["segments"][k]["peak_strain"], abs=5.1e-10)
        assert (row["limits"] == "ok") == r["within_limits"] == line["within_limits"]
        # the flag, from the ranges directly
        q = a[i, [1, 3]]
        inside = all(s.q_range[0] <= v <= s.q_range[1] for s, v in zip(rr.segments, q))
        assert r["within_limits"] == (inside and rr.robot.z0_range[0] <= a[i, 0] <= rr.robot.z0_range[1])
    assert rows[1]["limits"] == "OUTSIDE" and rows[0]["limits"] == "ok"


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(min_value=-1e7, max_value=1e7, allow_nan=False) | st.integers(-10**6, 10**6).map(
    lambda k: k / 2**11), min_size=1, max_size=20),  # and exact binary ties such as 0.5, 1.25, 2.00048828125
       st.integers(min_value=0, max_value=9))
def test_fixed_decimals_agree_with_python_formatting(values, decimals):
    mat = fixed(values, decimals)
    texts = [bytes(r[r != 0]).decode("ascii") for r in mat]
    for v, t in zip(values, texts):
        py = f"{v:.{decimals}f}"
        py = py[1:] if py.startswith("-") and float(py) == 0 else py  # −0 is written as 0
        # Python rounds the exact binary value; fixed rounds p = v · 10^d, itself rounded to p's ulp (p
        # < 2⁴⁰, else fixed uses Python's formatting): they can differ by one in the last decimal only
        # where p is within a few ulps of a tie
        p = abs(v) * 10**decimals
        if p >= 2.0**40 or abs(p % 1.0 - 0.5) > 4 * math.ulp(p):
            assert t == py
        else:
            assert abs(float(t) - v) <= (0.5 + 4 * math.ulp(p)) * 10**-decimals + math.ulp(v)
        assert not t.startswith("+") and "e" not in t and (decimals == 0) == ("." not in t)


def test_fixed_writes_values_too_large_for_int64_digits():
    v = [3e15, -2.5e14, 0.0]
    texts = [bytes(r[r != 0]).decode() for r in fixed(v, 6)]
    assert texts == [f"{x:.6f}" for x in v]


@pytest.mark.parametrize("keys", [("notches", "target"), ()], ids=["both", "neither"])
def test_a_robot_segment_with_both_or_neither_of_notches_and_target_is_named(keys, tmp_path, capsys):
    d = template("sec5_two_segment_nitinol")
    seg = d["segments"][1]
    if "notches" in keys:
        seg["notches"] = {"c": 1.0, "rows": [{"h": 1.0, "g_outer": 2.0, "g_inner": 1.5, "phi_outer": 0}]}
    else:
        seg.pop("target")
    f = tmp_path / "robot.json"
    f.write_text(json.dumps(d))
    assert main(["check", str(f)]) == 2
    err = capsys.readouterr().err
    assert "segments[1].notches|target:" in err
    assert ("not both" in err) == bool(keys)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
def test_a_design_file_that_is_a_fifo_or_a_directory_is_refused_by_name(tmp_path, capsys):
    folder = tmp_path / "robot.json"
    folder.mkdir()
    assert main(["check", str(folder)]) == 2
    assert f"design file {folder}: is a directory" in capsys.readouterr().err
    fifo = tmp_path / "fifo.json"
    os.mkfifo(fifo)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-m", "cppr_fab", "check", str(fifo)], capture_output=True, text=True,
                       timeout=120, env=env)  # a reader waiting for a writer would hang: the timeout fails it
    assert r.returncode == 2 and f"design file {fifo}: is a FIFO" in r.stderr


def test_non_finite_results_are_refused_naming_the_sets():
    from cppr_fab.app.joint_batch import refuse_non_finite

    sets = joints_file.parse_joints([{"segments": [{"q_mm": 0}, {"q_mm": 0}]}] * 30, 2, "s.json")
    tips = np.zeros((30, 4, 4))
    tips[[3, 7], 2, 1] = np.nan
    tips[11:30, 0, 0] = np.inf
    refuse_non_finite(sets, [np.zeros((30, 2))])  # all finite: nothing raised
    with pytest.raises(joints_file.JointsError) as e:
        refuse_non_finite(sets, [np.zeros((30, 2)), tips])
    text = e.value.format()
    assert "21 problem(s)" in text and "s.json: joints[3]: the model gives no finite pose" in text
    assert "joints[7]" in text and "… and 1 more" in text
