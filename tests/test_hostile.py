"""Hostile design files: every one is refused with exit 2 naming the field, no traceback, nothing written.

The cases are what a careless or hostile user can put in a file: documents that are not an object,
deep nesting, numbers that overflow a float or are finite but absurd (every number the schema
has, at ±1e308), counts no robot has, a chord error that would ask for billions of triangles,
repeated keys, lone surrogates, a name with a line break, upside-down ranges and a huge file.
Warnings are errors here: a number that would make numpy warn must be refused before it is used.
"""

from __future__ import annotations

import copy
import json
import os
import re
import subprocess
import sys

import pytest

from cppr_fab.app.cli import main
from cppr_fab.app.design_file import parse_design, schema
from cppr_fab.app.mesh_budget import MAX_TRIANGLES, estimated_triangles
from cppr_fab.fabrication import meshes
from cppr_fab.model.design import resolve
from helpers import ROOT, TEMPLATES, template

TABLE1 = template("table1_nitinol")  # laser, circle, notch table
ARC = template("design3_hexagon_arc160")  # print, hexagon, arc target
CURVATURE = template("design1_square_base_first")  # print, square, curvature target
POINTS = {**copy.deepcopy(ARC), "target": {"curve": {"type": "points", "points": [[0.5, 20], [4, 40], [10, 60]]},
                                            "n": 8, "beta": 0.5}}


def numeric_leaves(node: dict, path: str = "", seen: set | None = None, root: dict | None = None):
    """(path, schema node) of every number the design schema holds, $refs followed, each node once.

    Paths use ``[]`` for array items and ``{arc}`` … for the curve branches.
    """
    root = node if root is None else root
    seen = set() if seen is None else seen
    while "$ref" in node:
        node = {**root["$defs"][node["$ref"].split("/")[-1]], **{k: v for k, v in node.items() if k != "$ref"}}
    out = []
    if node.get("type") in ("number", "integer") and id(node) not in seen:
        seen.add(id(node))
        out.append((path, node))
    for key, sub in node.get("properties", {}).items():
        out += numeric_leaves(sub, f"{path}.{key}" if path else key, seen, root)
    if isinstance(node.get("items"), dict):
        out += numeric_leaves(node["items"], path + "[]", seen, root)
    for alt in node.get("oneOf", []):
        kind = alt.get("properties", {}).get("type", {}).get("const")
        out += numeric_leaves(alt, path + (f"{{{kind}}}" if kind else ""), seen, root)
    return out


def _base_for(path: str) -> tuple[dict, str]:
    """A template the number at ``path`` can be put in, and the path made concrete."""
    if path.startswith("target.curve"):
        kind = path[len("target.curve{"):].split("}")[0]
        base = {"arc": ARC, "points": POINTS, "curvature": CURVATURE}[kind]
        return base, "target.curve" + path.split("}", 1)[1]
    if path.startswith("target"):
        return ARC, path
    if path.startswith("material"):
        return {**copy.deepcopy(TABLE1), "material": {"name": "x", "E_GPa": 67, "strain_max": 0.06}}, path
    if path.startswith("loads"):  # an array of load-case objects
        return {**copy.deepcopy(TABLE1), "loads": [{"name": "a", "tip_force_N": [0, 0, 0], "tip_moment_Nmm": [0, 0, 0],
                                                   "gravity_m_s2": [0, 0, 0]}]}, path
    if path == "safety_factor":
        return {k: v for k, v in TABLE1.items() if k != "strain_design"}, path
    return TABLE1, path


def _put(data: dict, path: str, value) -> dict:
    """A copy of ``data`` with ``value`` at the dotted ``path`` (``[]`` = item 0; missing parents made)."""
    data = copy.deepcopy(data)
    keys = [int(k) if k.isdigit() else k for k in path.replace("[]", ".0").split(".")]
    node = data
    for key, nxt in zip(keys, keys[1:]):
        if isinstance(node, dict) and key not in node:
            node[key] = [250.0, 210.0, 210.0] if isinstance(nxt, int) else {}
        node = node[key]
    node[keys[-1]] = value
    return data


def _field(path: str) -> str:
    """The field name an error gives for a ``numeric_leaves`` path."""
    return re.sub(r"\{\w+\}", "", path).replace("[]", "[0]")


ABSURD = [(f"{path} = {sign:+.0f}e308", json.dumps(_put(*_base_for(path), sign * 1e308)), _field(path))
          for path, _ in numeric_leaves(schema()) for sign in (1.0, -1.0)]


def _text(data: dict) -> str:
    return json.dumps(data)


def _rows(n: int) -> dict:
    rows = (TABLE1["notches"]["rows"] * (n // 10 + 1))[:n]
    return _put(TABLE1, "notches.rows", rows)


T1 = _text(TABLE1)
OTHER = [
    # documents that are not an object
    ("a number", "5", "(design)"),
    ("null", "null", "(design)"),
    ("an array", "[]", "(design)"),
    ("a string", '"design"', "(design)"),
    ("true", "true", "(design)"),
    # nesting
    ("arrays 1000 deep", "[" * 1000 + "]" * 1000, "(file)"),
    ("objects 1000 deep", '{"a":' * 1000 + "1" + "}" * 1000, "(file)"),
    ("description 40 deep", _text(_put(TABLE1, "description", json.loads("[" * 40 + "]" * 40))), "description"),
    # numbers that overflow a float
    ("od 1 and 400 zeros", T1.replace('"od": 4.02', '"od": 1' + "0" * 400), "outer_tube.od"),
    ("base_length -1 and 400 zeros", T1.replace('"base_length": 10.0', '"base_length": -1' + "0" * 400), "base_length"),
    ("h with 5000 digits", T1.replace('"h": 2.17', '"h": ' + "9" * 5000), "notches.rows[0].h"),
    ("od 1e400", T1.replace('"od": 4.02', '"od": 1e400'), "outer_tube.od"),
    ("NaN literal", T1.replace('"c": 3.27', '"c": NaN'), "notches.c"),
    ("Infinity literal", T1.replace('"tip_length": 0.0', '"tip_length": Infinity'), "tip_length"),
    ("-Infinity literal", T1.replace('"q_min": -3.25', '"q_min": -Infinity'), "actuation.q_min"),
    # counts no robot has
    ("n = 1e30", _text(_put(ARC, "target.n", 10 ** 30)), "target.n"),
    ("n = 1e6", _text(_put(ARC, "target.n", 10 ** 6)), "target.n"),
    ("n = 2001", _text(_put(ARC, "target.n", 2001)), "target.n"),
    ("2001 notch rows", _text(_rows(2001)), "notches.rows"),
    ("100 000 curvature samples", _text(_put(CURVATURE, "target.curve.kappa", [0.01] * 100_000)), "target.curve.kappa"),
    # the mesh budget
    ("chord 1e-9 mm", _text(_put(TABLE1, "resolution.chord_mm", 1e-9)), "resolution.chord_mm"),
    ("chord 1e-6 mm: 3000 segments a circle", _text(_put(TABLE1, "resolution.chord_mm", 1e-6)), "resolution.chord_mm"),
    ("chord 1e-4 mm on 2000 notches", _text(_put(_rows(2000), "resolution.chord_mm", 1e-4)), "resolution.chord_mm"),
    ("target n 2000, chord 2e-4", _text(_put({**{k: v for k, v in POINTS.items() if k != "hexagon_od"}, "section": "circle"},
                                                   "resolution.chord_mm", 2e-4)
                                        ).replace('"n": 8', '"n": 2000'), "resolution.chord_mm"),
    # repeated keys
    ("duplicate top-level key", T1[:-1] + ', "name": "other"}', "name"),
    ("duplicate key in a tube", T1.replace('"od": 4.02', '"od": 4.02, "od": 5'), "outer_tube.od"),
    ("duplicate key in a notch row", T1.replace('"h": 2.17', '"h": 2.17, "h": 2.0'), "notches.rows[0].h"),
    # text that is not Unicode, names that are not names
    ("lone surrogate in description", T1.replace('"description": "', '"description": "\\ud800'), "description"),
    ("lone surrogate in name", T1.replace('"name": "table1', '"name": "\\udfff'), "name"),
    ("lone surrogate in a key", T1[:-1] + ', "\\ud800": 1}', "\\ud800"),
    ("name with a trailing newline", _text(_put(TABLE1, "name", "evil\n")), "name"),
    ("laser on code with a line break", _text(_put(TABLE1, "fabrication.laser.laser_on_code", "M3\n")),
     "fabrication.laser.laser_on_code"),
    ("gas code with a line break", _text(_put(TABLE1, "fabrication.laser.gas_off_code", "M9\n")),
     "fabrication.laser.gas_off_code"),
    ("name with a trailing CR", _text(_put(TABLE1, "name", "evil\r")), "name"),
    ("name with a space", _text(_put(TABLE1, "name", "a b")), "name"),
    ("name of 101 characters", _text(_put(TABLE1, "name", "a" * 101)), "name"),
    ("description of 20 000 characters", _text(_put(TABLE1, "description", "x" * 20_000)), "description"),
    ("material name of 300 characters", _text(_put(TABLE1, "material", {"name": "m" * 300, "E_GPa": 67,
                                                                         "strain_max": 0.06})), "material.name"),
    # ranges upside down, numbers too small to use
    ("q_min above q_max", _text(_put(TABLE1, "actuation", {"q_min": 4.0, "q_max": -4.0})), "actuation.q_min"),
    ("clearance min above max", _text(_put(TABLE1, "fabrication.clearance_mm", {"min": 1.0, "max": 0.5})),
     "fabrication.clearance_mm.min"),
    ("feed 1e-300 mm/min", _text(_put(TABLE1, "fabrication.laser.feed_mm_min", 1e-300)), "fabrication.laser.feed_mm_min"),
    ("feed 1 mm/min", _text(_put(TABLE1, "fabrication.laser.feed_mm_min", 1.0)), "fabrication.laser.feed_mm_min"),
    ("mark feed 1e-300", _text(_put(TABLE1, "fabrication.laser.mark_feed_mm_min", 1e-300)),
     "fabrication.laser.mark_feed_mm_min"),
    ("modulus 1e-300 GPa", _text(_put(TABLE1, "material", {"name": "x", "E_GPa": 1e-300, "strain_max": 0.06})),
     "material.E_GPa"),
    ("strain 1e-300", _text(_put(TABLE1, "strain_design", 1e-300)), "strain_design"),
    ("notch 1e-300 mm long", _text(_put(TABLE1, "notches.rows[].h", 1e-300)), "notches.rows[0].h"),
    ("wall 1e-300 mm", _text(_put(TABLE1, "inner_tube.wall", 1e-300)), "inner_tube.wall"),
]
CASES = ABSURD + OTHER


def test_the_suite_is_as_large_as_promised():
    assert len(CASES) >= 60
    assert len(ABSURD) >= 2 * 40  # every number of the schema, too large and too small


def test_every_hostile_text_differs_from_the_template_it_edits():
    # a str.replace whose needle left the template would hand the valid Table I file to the test below
    assert not [name for name, text, _ in CASES if text == T1]


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_hostile_file_exits_2_names_the_field_and_writes_nothing(case, tmp_path, capsys):
    _, text, field = case
    f = tmp_path / "hostile.json"
    f.write_bytes(text.encode("utf-8", "surrogatepass"))
    out = tmp_path / "out"
    for argv in (["build", str(f), "-q", "-o", str(out)], ["check", str(f)], ["design", str(f), "-o", str(out)],
                 ["simulate", str(f), "--q", "1"]):
        code = main(argv)
        err = capsys.readouterr().err
        assert code == 2, (argv, err)
        assert f"  - {field}" in err, err
        assert "Traceback" not in err
    assert not out.exists()


def test_a_200_mb_file_is_refused_unread(tmp_path, capsys):
    f = tmp_path / "huge.json"
    with open(f, "wb") as fh:
        fh.write(b'{"format": 1, "description": "')
        fh.truncate(200 * 1024 * 1024)  # sparse: 200 MB on paper, nothing on disk
    assert main(["build", str(f), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "(file): larger than the 1024 KiB limit" in err
    assert not (tmp_path / "out").exists()


SAMPLE = [c for c in OTHER if c[0] in ("a number", "arrays 1000 deep", "od 1 and 400 zeros", "n = 1e30",
                                       "chord 1e-9 mm", "lone surrogate in description", "duplicate top-level key",
                                       "feed 1e-300 mm/min")]


@pytest.mark.parametrize("case", SAMPLE, ids=[c[0] for c in SAMPLE])
def test_hostile_file_in_a_real_process(case, tmp_path):
    """The executable itself, warnings shown: exit 2, the field, no traceback, no warning, no -o folder."""
    _, text, field = case
    f = tmp_path / "hostile.json"
    f.write_bytes(text.encode("utf-8", "surrogatepass"))
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONWARNINGS": "always"}
    r = subprocess.run([sys.executable, "-m", "cppr_fab", "build", str(f), "-o", str(out)], capture_output=True,
                       text=True, env=env, timeout=120)
    assert r.returncode == 2, r.stderr
    assert f"  - {field}" in r.stderr
    assert "Traceback" not in r.stderr and "Warning" not in r.stderr
    assert not out.exists()


@pytest.mark.parametrize("q", ["nan", "inf", "-inf", "1e400", "1,nan", "1e308"])
def test_simulate_refuses_q_that_is_not_a_finite_actuation(q, capsys):
    assert main(["simulate", str(ROOT / "templates" / "table1_nitinol.json"), f"--q={q}"]) == 2
    err = capsys.readouterr().err
    assert "--q" in err and "Traceback" not in err


# --------------------------------------------------------------------------- the bounds themselves


def _range(node: dict) -> str:
    lo, hi = node.get("minimum", node.get("exclusiveMinimum")), node.get("maximum", node.get("exclusiveMaximum"))
    return f"{'[' if 'minimum' in node else '('}{lo:g}, {hi:g}{']' if 'maximum' in node else ')'}"


def test_every_number_in_the_schema_has_both_bounds_and_is_documented():
    """docs/design-file.md states each range on a line that names the key (Limits or laser table)."""
    lines = (ROOT / "docs" / "design-file.md").read_text("utf-8").splitlines()
    named = [({t.split(".")[-1].replace("[]", "") for t in re.findall(r"`([^`]+)`", ln)}, ln) for ln in lines]
    for path, node in numeric_leaves(schema()):
        bounded = ("minimum" in node or "exclusiveMinimum" in node) and ("maximum" in node or "exclusiveMaximum" in node)
        assert bounded, f"{path}: every number needs a physical range"
        leaf = re.sub(r"\{\w+\}", "", path).replace("[]", "").split(".")[-1]
        assert any(leaf in keys and _range(node) in ln for keys, ln in named), (path, _range(node))


def test_every_array_and_text_is_bounded():
    def walk(node, path):
        while "$ref" in node:
            node = schema()["$defs"][node["$ref"].split("/")[-1]]
        if node.get("type") == "array":
            assert "maxItems" in node, path
        if node.get("type") == "string" and "enum" not in node:
            assert "maxLength" in node, path
        for k, sub in node.get("properties", {}).items():
            walk(sub, f"{path}.{k}")
        if isinstance(node.get("items"), dict):
            walk(node["items"], path + "[]")
        for alt in node.get("oneOf", []):
            walk(alt, path)

    walk(schema(), "")


@pytest.mark.parametrize("path", TEMPLATES, ids=[p.stem for p in TEMPLATES])
def test_the_triangle_estimate_is_above_the_mesh_and_not_far(path):
    """The budget is judged on an estimate: it must not undercount (or the budget means nothing)
    nor overcount by more than 2.5× (or honest designs are refused)."""
    d = resolve(parse_design(json.loads(path.read_text()))).design
    m = meshes.build_meshes(d)
    for which, tube in (("outer", d.outer), ("inner", d.inner)):
        got = len(getattr(m, which).faces)
        est = estimated_triangles(tube.section, d.notches.n, d.chord_mm, ridges=which == "outer" and d.ridges.enabled)
        assert got <= est <= 2.5 * got, (which, got, est)
        assert est < MAX_TRIANGLES


def test_the_least_chord_offered_is_within_budget():
    data = _put(_rows(2000), "resolution.chord_mm", 1e-4)
    with pytest.raises(Exception) as e:
        parse_design(data)
    text = str(e.value)
    least = float(text.split("use chord_mm >= ")[1].split()[0])
    ok = parse_design(_put(data, "resolution.chord_mm", least * 1.01))  # 3 significant digits
    for tube in (ok.outer, ok.inner):
        assert estimated_triangles(tube.section, 2000, ok.chord_mm, ridges=False) <= MAX_TRIANGLES


def test_every_template_sits_inside_the_bounds():
    for path in TEMPLATES:
        parse_design(json.loads(path.read_text()))  # raises if a bound refused it
