"""Hostile measurement CSVs for ``compare`` (issue 19 item 5): each is refused with exit 2, a message
naming the file and the line and column (or byte), and nothing written; the reader's grouping is
checked against a plain-Python regrouping of the same rows written in the test."""

from __future__ import annotations

import codecs
import os
import random
import subprocess
import sys

import numpy as np
import pytest

from cppr_fab.app import tracking_io
from cppr_fab.app.cli import main
from cppr_fab.app.input_files import MAX_LISTED
from cppr_fab.app.tracking_io import read_measured_csv, tracking_csv
from cppr_fab.app.robot_file import load_robot
from cppr_fab.model.design import resolve
from cppr_fab.model.tracking import tracking_points
from helpers import ROOT

TABLE1 = ROOT / "templates" / "table1_nitinol.json"
N = 10  # Table I's notches


@pytest.fixture(scope="module")
def good() -> str:
    """A valid measurement: the model itself at q = 0 and 2 mm (header, 2 × 11 rows)."""
    d = resolve(load_robot(TABLE1).segments[0].design).design
    return tracking_csv(tracking_points(d, [0.0, 2.0]))


def _row(text: str, k: int, field: int, value: str) -> str:
    lines = text.splitlines()
    cells = lines[k - 1].split(",")
    cells[field] = value
    lines[k - 1] = ",".join(cells)
    return "\n".join(lines) + "\n"


def _latin1(text: str) -> bytes:
    data = _row(text, 3, 2, "1.5é").encode("latin-1")
    return data


# (id, bytes of the file from the valid text, what the message must say)
CASES = [
    ("binary", lambda t: b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 8, "is not UTF-8 text: byte 0 (0x89)"),
    ("utf16", lambda t: t.encode("utf-16"), "UTF-16 byte-order mark"),
    ("utf16be-no-bom", lambda t: t.encode("utf-16-be"), "NUL character"),
    ("latin1", _latin1, "is not UTF-8 text: byte {latin1}"),
    ("field-over-csv-limit", lambda t: _row(t, 2, 2, "1" * 131_073).encode(), "line 2: is longer than 512"),
    ("superscript-notch", lambda t: _row(t, 2, 1, "²").encode(), "line 2, column notch"),
    ("fullwidth-notch", lambda t: _row(t, 2, 1, "１").encode(), "line 2, column notch"),
    ("arabic-indic-x", lambda t: _row(t, 3, 2, "١٫٥").encode(), "line 3, column x_mm"),
    ("fullwidth-x", lambda t: _row(t, 3, 2, "１.5").encode(), "line 3, column x_mm"),
    ("underscore-x", lambda t: _row(t, 3, 2, "1_000").encode(), "line 3, column x_mm"),
    ("inf-q", lambda t: _row(t, 4, 0, "inf").encode(), "line 4, column q_mm"),
    ("nan-z", lambda t: _row(t, 4, 3, "nan").encode(), "line 4, column z_mm"),
    ("huge-x", lambda t: _row(t, 5, 2, "1e5").encode(), "line 5, column x_mm"),
    ("huge-angle", lambda t: _row(t, 5, 4, "-4000").encode(), "line 5, column angle_deg"),
    ("huge-q", lambda t: _row(t, 5, 0, "1e300").encode(), "line 5, column q_mm"),
    ("notch-zero", lambda t: _row(t, 2, 1, "0").encode(), "line 2, column notch"),
    ("notch-huge-int", lambda t: _row(t, 2, 1, "9" * 5000).encode(), "line 2: is longer than 512"),
    ("notch-400-digits", lambda t: _row(t, 2, 1, "9" * 400).encode(), "line 2, column notch"),
    ("unclosed-quote", lambda t: _row(t, 3, 2, '"1.5').encode(), "line 3: is not a CSV record"),
    ("nul-in-line", lambda t: _row(t, 3, 2, "1\0").encode(), "line 3: holds a NUL character"),
    ("beyond-pull-limit", lambda t: t.replace("2.0,", "23.0,").encode(), "column q_mm"),
    ("empty", lambda t: b"", "line 1 (header)"),
    ("header-only", lambda t: t.splitlines()[0].encode() + b"\n", "has no data rows"),
]


@pytest.mark.parametrize("make,needle", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_hostile_measurement_exits_2_naming_file_and_field(make, needle, good, tmp_path, capsys):
    data = make(good)
    if "{latin1}" in needle:  # the offset of 'é' in the Latin-1 bytes, found independently of the reader
        needle = needle.format(latin1=data.index("é".encode("latin-1")))
    bad = tmp_path / "bad.csv"
    bad.write_bytes(data)
    out = tmp_path / "out"
    assert main(["compare", str(TABLE1), str(bad), "-o", str(out)]) == 2
    captured = capsys.readouterr()
    assert needle in captured.err and str(bad) in captured.err and "invalid measurement" in captured.err
    assert "Traceback" not in captured.err and captured.out == ""
    assert not out.exists()  # nothing written


def test_a_million_duplicates_list_twenty_and_count_the_rest(good, tmp_path, capsys):
    lines = good.splitlines()
    rows = 200_000  # the listing must not grow with the rows (the 10⁶ printed 127 MB)
    bad = tmp_path / "dup.csv"
    bad.write_text(lines[0] + "\n" + (lines[1] + "\n") * rows)
    assert main(["compare", str(TABLE1), str(bad), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    # rows − 1 repeats of notch 1 and one q lacking notches 2 … 10: counted by hand
    assert f"invalid measurement: {rows} problem(s)" in err
    assert err.count("repeats notch 1") == MAX_LISTED
    assert f"and {rows - MAX_LISTED} more (the first {MAX_LISTED} are listed)" in err
    assert len(err) < 5000


def test_more_rows_than_the_bound_are_refused(good, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(tracking_io, "MAX_ROWS", 15)  # the bound's mechanism; 10⁶ rows is bench/ work
    bad = tmp_path / "long.csv"
    bad.write_text(good)  # 22 rows
    assert main(["compare", str(TABLE1), str(bad), "-o", str(tmp_path / "out")]) == 2
    assert "line 17: more than 15 data rows" in capsys.readouterr().err


def test_a_file_over_the_byte_bound_is_refused_unread(good, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(tracking_io, "MAX_BYTES", 100)
    bad = tmp_path / "big.csv"
    bad.write_text(good)
    assert main(["compare", str(TABLE1), str(bad), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"measurement file {bad}: is {len(good.encode())} bytes, larger than" in err


def test_a_directory_is_refused(tmp_path, capsys):
    assert main(["compare", str(TABLE1), str(tmp_path), "-o", str(tmp_path / "out")]) == 2
    assert f"measurement file {tmp_path}: is a directory" in capsys.readouterr().err


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
def test_a_fifo_is_refused_at_once(tmp_path):
    fifo = tmp_path / "m.csv"
    os.mkfifo(fifo)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    # a reader that waited for a writer would hang: the timeout turns that into a failure
    r = subprocess.run([sys.executable, "-m", "cppr_fab", "compare", str(TABLE1), str(fifo), "-o", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 2 and "is a FIFO" in r.stderr and str(fifo) in r.stderr


def test_bom_quotes_blanks_and_crlf_read_as_the_plain_file(good, tmp_path):
    plain = read_measured_csv(good, N)
    lines = good.splitlines()
    fancy = [lines[0]] + [f'"{ln.split(",")[0]}",' + ",".join(ln.split(",")[1:]) if k % 3 == 0 else ln
                          for k, ln in enumerate(lines[1:])]
    fancy.insert(5, "   ")
    path = tmp_path / "fancy.csv"
    path.write_bytes(codecs.BOM_UTF8 + "\r\n".join(fancy).encode() + b"\r\n")
    m = tracking_io.read_measured_file(path, N)
    assert m.q.tolist() == plain.q.tolist()
    assert np.array_equal(m.bases, plain.bases) and np.array_equal(m.tips, plain.tips, equal_nan=True)


def test_grouping_matches_a_plain_regrouping_of_shuffled_rows():
    """Rows of 40 configurations in random order, tips on some: the reader's arrays against a dict
    regrouping written here (the first line of each q, bases by notch, NaN tips where absent)."""
    rng = random.Random(7)
    rows = []
    for g in range(40):
        q = round(rng.uniform(-3, 3), 4)
        for k in range(N + (g % 3 == 0)):
            rows.append((q, "tip" if k == N else str(k + 1), round(rng.uniform(-50, 50), 6),
                         round(rng.uniform(0, 60), 6)))
    rng.shuffle(rows)
    text = "notch,x_mm,q_mm,z_mm\n" + "".join(f"{n},{x},{q},{z}\n" for q, n, x, z in rows)  # columns reordered
    m = read_measured_csv(text, N)
    ref: dict[float, dict] = {}
    for line, (q, n, x, z) in enumerate(rows, start=2):
        ref.setdefault(q, {"line": line})[n] = (x, z)
    assert m.q.tolist() == list(ref)
    assert list(m.rows) == [g["line"] for g in ref.values()]
    for i, g in enumerate(ref.values()):
        assert m.bases[i].tolist() == [list(g[str(k + 1)]) for k in range(N)]
        if "tip" in g:
            assert m.tips[i].tolist() == list(g["tip"])
        else:
            assert np.isnan(m.tips[i]).all()


def test_many_actuations_draw_twelve_and_print_fifty(good, tmp_path, capsys):
    d = resolve(load_robot(TABLE1).segments[0].design).design
    qs = np.linspace(-2.0, 2.5, 60)
    path = tmp_path / "many.csv"
    path.write_text(tracking_csv(tracking_points(d, qs)))
    assert main(["compare", str(TABLE1), str(path), "-o", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "the 50 largest RMS errors of 60 measured actuations" in out
    from cppr_fab.report.compare import MAX_DRAWN, drawn

    share = np.random.default_rng(1).uniform(size=60)
    pick = drawn(share)
    assert len(pick) == MAX_DRAWN and int(np.argmax(share)) in pick and list(pick) == sorted(set(pick))
    assert list(drawn(share[:5])) == [0, 1, 2, 3, 4]
