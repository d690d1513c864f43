"""The command line: design, simulate, help and version."""

from __future__ import annotations

import io
import json
import re
import subprocess
import sys

import pytest

from cppr_fab import __version__
from cppr_fab.app.cli import main
from cppr_fab.model.design import resolve
from cppr_fab.app.design_file import load_design
from helpers import ROOT, needs_fea, uniform_design

ARC = ROOT / "templates" / "design3_hexagon_arc160.json"
TABLE1 = ROOT / "templates" / "table1_nitinol.json"


def test_design_writes_a_complete_buildable_design(tmp_path, capsys):
    assert main(["design", str(ARC), "-o", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "g_o mm" in out and "kappa" in out and "strain" in out
    written = tmp_path / "design3_hexagon_arc160.json"
    d = load_design(written)
    assert d.notches is not None and d.notches.n == 10 and d.target is None
    # designing the written file again changes nothing (it is a notch table now)
    r0, r1 = resolve(load_design(ARC)), resolve(d)
    assert r1.q == pytest.approx(r0.q, rel=1e-9)
    # same input → byte-identical output
    first = written.read_bytes()
    assert main(["design", str(ARC), "-o", str(tmp_path)]) == 0
    assert written.read_bytes() == first


def test_simulate_json_reports_every_q(capsys):
    assert main(["simulate", str(TABLE1), "--q", "-4,0,4", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    res = data["results"]
    assert [r["q_mm"] for r in res] == [-4.0, 0.0, 4.0]
    assert res[1]["tip_x_mm"] == 0 and res[1]["tau_N"] == 0
    assert res[2]["tip_x_mm"] > 0 > res[0]["tip_x_mm"]
    assert res[2]["peak_strain"] == pytest.approx(0.02, rel=0.01)


def test_simulate_table_and_bad_q(capsys):
    assert main(["simulate", str(TABLE1), "--q=1,2"]) == 0
    assert "tip x mm" in capsys.readouterr().out
    assert main(["simulate", str(TABLE1), "--q", "abc"]) == 2
    assert "--q" in capsys.readouterr().err
    assert main(["simulate", str(TABLE1), "--q", "1000"]) == 2
    assert "pull limit" in capsys.readouterr().err


def test_simulate_designs_a_target_first(capsys):
    assert main(["simulate", str(ARC), "--q", "5", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["results"][0]["tip_x_mm"] > 0


@pytest.mark.parametrize("cmd", [[], ["build"], ["design"], ["simulate"], ["check"], ["explore"]])
def test_help_on_every_command(cmd):
    r = subprocess.run([sys.executable, "-m", "cppr_fab", *cmd, "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "usage: cppr-fab" in r.stdout


def test_version():
    r = subprocess.run([sys.executable, "-m", "cppr_fab", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == f"cppr-fab {__version__}"


# What each command may import: `check`, `simulate` and `design` never draw or mesh, so they load
# neither matplotlib nor manifold3d nor trimesh (their geometry rules are fabrication.feasibility and
# .placement, pure arithmetic); `build --no-figures` draws nothing, so it loads no matplotlib. No
# command but explore (and fea asked for a cluster) loads its extra (dask, distributed, pyarrow, optuna),
# and `build --no-step` not OpenCASCADE (OCP, the step extra): each is reported here.
_IMPORTS = ("import json, sys; from cppr_fab.app.cli import main; rc = main(sys.argv[1:]); "
            "top = {m.split('.')[0] for m in sys.modules}; "
            "print(json.dumps({'rc': rc, 'heavy': sorted(top & {'matplotlib', 'manifold3d', 'trimesh', "
            "'dask', 'distributed', 'pyarrow', 'optuna', 'OCP'})}))")


def _heavy_imports(*argv) -> dict:
    r = subprocess.run([sys.executable, "-c", _IMPORTS, *map(str, argv)], capture_output=True, text=True, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


_COMMANDS = {"check": ("--json",), "simulate": ("--q=-1,1", "--json"), "design": ("-o", "{tmp}")}


def _command_imports(command: str, name: str, tmp) -> dict:
    extra = [a.format(tmp=tmp) for a in _COMMANDS[command]]
    return _heavy_imports(command, ROOT / "templates" / f"{name}.json", *extra)


@pytest.mark.parametrize("command", list(_COMMANDS))
@pytest.mark.parametrize("name", ["design3_hexagon_arc160", "table1_nitinol", "nitinol_radial_s_curve"])
def test_commands_that_draw_and_mesh_nothing_import_neither(command, name, tmp_path):
    assert _command_imports(command, name, tmp_path) == {"rc": 0, "heavy": []}


@needs_fea
def test_fea_without_a_cluster_imports_no_dask(tmp_path):
    # one cheap cell solved in process (a square 1 mm notch, the default mesh only): Dask is the
    # --workers/--scheduler path's alone
    f = tmp_path / "one.json"
    f.write_text(json.dumps(uniform_design(1, section="square", h=1.0, c=1.0)))
    out = _heavy_imports("fea", f, "--no-fine", "--json")
    assert out["rc"] == 0 and not {"dask", "distributed"} & set(out["heavy"])


# What a command may leave out (#23 item 4, start-up): the loaded solve is imported only for a design
# with loads or requirements, scipy.interpolate (the desired curve's splines, the design method's
# inverse) only for a design made from a target, and a laser design's jobs and G-code only where
# files are written (check reads the laser settings alone). Several commands in one interpreter: what
# the first imports stays imported, so each case lists what none of them may need.
_UNNEEDED = {"cppr_fab.model.statics", "cppr_fab.model.response", "cppr_fab.model.load_path",
                 "cppr_fab.checks.load_capacity", "cppr_fab.model.robot_loads", "cppr_fab.model.robot_response",
                 "cppr_fab.model.robot_statics", "cppr_fab.fabrication.laser.job", "cppr_fab.fabrication.laser.gcode"}
_MODULES = ("import json, sys; from cppr_fab.app.cli import main; "
            "rcs = [main(a.split('|')) for a in sys.argv[1:]]; "
            "print(json.dumps({'rc': rcs, 'modules': sorted(sys.modules)}))")


def _modules_after(*commands: str) -> dict:
    r = subprocess.run([sys.executable, "-c", _MODULES, *commands], capture_output=True, text=True, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("commands, absent", [
    ((f"check|{TABLE1}|--json", f"simulate|{TABLE1}|--q=-1,1|--json"), _UNNEEDED | {"scipy.interpolate"}),
    ((f"check|{ROOT / 'templates' / 'sec5_two_segment_nitinol.json'}|--json",), _UNNEEDED),
], ids=["notch-table", "robot"])
def test_commands_import_only_what_the_design_needs(commands, absent):
    out = _modules_after(*commands)
    assert out["rc"] == [0] * len(commands)
    assert "cppr_fab.checks.loads" in out["modules"]  # the rule group ran, without its solver
    assert sorted(absent & set(out["modules"])) == []


def test_build_without_figures_imports_no_matplotlib(tmp_path):
    out = _heavy_imports("build", "--no-step", TABLE1, "-q", "--no-figures", "-o", tmp_path)
    assert out == {"rc": 0, "heavy": ["manifold3d", "trimesh"]}  # the meshes, but nothing drawn
    assert not list((tmp_path / "table1_nitinol").glob("*.png"))


# --------------------------------------------------------------------------- quiet and summaries


def _spinning_hexagon(tmp_path):
    """Design 3 with Table II's own inner tube: it spins in the bore, so C102 fails."""
    data = json.loads(ARC.read_text())
    data["inner_tube"]["od"] = 6.54
    path = tmp_path / "spins.json"
    path.write_text(json.dumps(data))
    return path


def _summary_counts(line: str) -> dict:
    m = re.fullmatch(r"(\d+) pass, (\d+) warn, (\d+) fail", line)
    assert m, line
    return dict(zip(("pass", "warn", "fail"), map(int, m.groups())))


def test_check_ends_with_a_summary_and_problems_prints_only_warnings_and_failures(tmp_path, capsys):
    f = _spinning_hexagon(tmp_path)
    assert main(["check", str(f), "--json"]) == 1
    every = json.loads(capsys.readouterr().out)
    want = {s: sum(c["status"] == s for c in every) for s in ("pass", "warn", "fail")}
    assert want["fail"] >= 1 and want["pass"] > 0

    assert main(["check", str(f)]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(every) + 1  # one line per result, then the summary
    assert _summary_counts(lines[-1]) == want

    assert main(["check", str(f), "--problems"]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == want["warn"] + want["fail"] + 1
    assert all(ln.split()[0] in ("WARN", "FAIL") for ln in lines[:-1])
    assert any(ln.startswith("FAIL C102") for ln in lines)
    assert _summary_counts(lines[-1]) == want  # the summary still counts every result

    assert main(["check", str(f), "--problems", "--json"]) == 1
    shown = json.loads(capsys.readouterr().out)
    assert [c for c in every if c["status"] != "pass"] == shown


def test_quiet_build_prints_only_failures_and_the_folder(tmp_path, capsys):
    f = _spinning_hexagon(tmp_path)
    out = tmp_path / "out"
    assert main(["build", "--no-step", str(f), "-o", str(out), "-q", "--no-figures"]) == 1
    cap = capsys.readouterr()
    err = cap.err.splitlines()
    assert err and all(ln.startswith("FAIL ") for ln in err)
    assert any(ln.startswith("FAIL C102 clearance.rotation") for ln in err)
    assert cap.out.splitlines() == [f"wrote {out / 'design3_hexagon_arc160'}"]
    # without -q: the same failures and the summary line as well; no progress, stderr not being a
    # terminal (docs/commands.md: CPPR_FAB_PROGRESS=1 asks for it through a pipe, test_build.py)
    assert main(["build", "--no-step", str(f), "-o", str(out), "--no-figures"]) == 1
    err2 = capsys.readouterr().err.splitlines()
    assert [ln for ln in err2 if ln.startswith("FAIL ")] == err
    assert not any(ln.startswith("[") for ln in err2)
    # the build also runs C610 on its meshes, which the line says (check has no meshes)
    assert re.fullmatch(r"checks: \d+ pass, \d+ warn, \d+ fail \(2 of them, C610, judge the written files, .*\)",
                        err2[-1]), err2[-1]
    counts = _summary_counts(err2[-1].removeprefix("checks: ").split(" (")[0])
    assert counts["fail"] == len(err)
    warn_lines = [ln for ln in err2 if ln.startswith("WARN ")]
    assert len(warn_lines) == counts["warn"]  # every warning named in one line, not only counted


def test_check_lines_name_the_notch_once(capsys):
    """#18 item 1: ``notch j`` once per line (the messages begin with it), code, notch and message."""
    path = str(ROOT / "templates" / "table1_nitinol.json")
    assert main(["check", path, "--json"]) == 0
    every = json.loads(capsys.readouterr().out)
    assert main(["check", path, "--problems"]) == 0
    lines = capsys.readouterr().out.splitlines()[:-1]
    problems = [c for c in every if c["status"] != "pass"]
    assert len(lines) == len(problems) > 0
    for ln, c in zip(lines, problems):
        assert ln.count(f"notch {c['notch']}") == 1, ln
        assert ln.startswith(f"{c['status'].upper()} {c['code']} {c['name']} notch {c['notch']}: "), ln
        assert c["message"].startswith(f"notch {c['notch']}: ")  # what the line leaves out is exactly the prefix
        assert ln.endswith(c["message"].removeprefix(f"notch {c['notch']}: ")), ln


@pytest.mark.parametrize("argv,paused", [
    (["check", str(ROOT / "templates" / "table1_nitinol.json")], True),
    (["build", "--no-step", str(ROOT / "templates" / "table1_nitinol.json"), "--no-figures", "-q"], True),
    (["build", "--no-step", str(ROOT / "templates" / "table1_nitinol.json"), "--fea", "-q"], False),
    (["fea", str(ROOT / "templates" / "table1_nitinol.json")], False),
])
def test_the_cyclic_collector_is_paused_for_a_command_and_restored(argv, paused, monkeypatch, tmp_path):
    """Paused while a bounded command runs, kept for the finite-element solves, and as it was after
    (on or off), whatever the command returns."""
    import gc

    from cppr_fab.app import cli

    seen = []
    monkeypatch.setitem(cli.COMMANDS, argv[0], lambda args: seen.append(gc.isenabled()) or 0)
    assert gc.isenabled()
    assert cli.main(argv + (["-o", str(tmp_path)] if argv[0] == "build" else [])) == 0
    assert seen == [not paused] and gc.isenabled()
    gc.disable()
    try:
        cli.main(argv + (["-o", str(tmp_path)] if argv[0] == "build" else []))
        assert seen[-1] is False and not gc.isenabled()  # a caller's choice is left alone
    finally:
        gc.enable()


def test_the_last_command_of_a_process_leaves_the_collector_off(monkeypatch):
    """The executable's command (then_exit) does not turn the collector back on, which would first
    scan all the command made; a library caller's command does."""
    import gc

    from cppr_fab.app import cli

    monkeypatch.setitem(cli.COMMANDS, "check", lambda args: 0)
    argv = ["check", str(TABLE1)]
    try:
        assert cli.main(argv) == 0 and gc.isenabled()
        assert cli.main(argv, then_exit=True) == 0 and not gc.isenabled()
    finally:
        gc.enable()


@pytest.mark.parametrize("argv", [["build", "--no-step", str(TABLE1), "-q", "--no-figures"], ["check", str(TABLE1)]])
def test_the_executable_exits_with_nothing_on_stderr(argv, tmp_path):
    """A whole process with the collector off to the end: the interpreter's last pass still frees
    every cycle, so manifold3d's bindings report no leaked objects (they did when the objects were
    frozen instead)."""
    extra = ["-o", str(tmp_path)] if argv[0] == "build" else []
    proc = subprocess.run([sys.executable, "-m", "cppr_fab", *argv, *extra], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""


# --------------------------------------------------------------------------- progress rule


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize("terminal, env, quiet, shown", [
    (True, None, False, True), (False, None, False, False),  # the rule: on a terminal only
    (False, "1", False, True), (True, "0", False, False),    # the override, both ways
    (True, "1", True, False), (True, "yes", False, True)])   # -q always wins; another value: the rule
def test_progress_shows_on_a_terminal_unless_told_otherwise(terminal, env, quiet, shown, monkeypatch):
    from cppr_fab.app.cli_common import Progress

    err = _Terminal() if terminal else io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    if env is None:
        monkeypatch.delenv("CPPR_FAB_PROGRESS", raising=False)
    else:
        monkeypatch.setenv("CPPR_FAB_PROGRESS", env)
    p = Progress(quiet, 2)
    p("first")
    p.count(3, "candidates")
    p.close()
    text = err.getvalue()
    assert bool(text) == shown
    if shown:  # stages numbered; a count redrawn in place on a terminal, a line of its own through a pipe
        assert text.startswith("[1/2] first\n") and "4/2 candidates (" in text
        assert ("\r4/2" in text) == terminal and text.endswith("\n")
