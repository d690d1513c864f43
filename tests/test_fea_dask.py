"""``cppr-fab fea --workers/--scheduler``: the notch cells as Dask tasks give the serial numbers bit
for bit and leave no process behind; an unreachable scheduler and bad options are bad input.

The cells are the cheapest the FEA has: a two-notch square design of 1 mm notches and rigid
parts, the default mesh only (--no-fine): two distinct cells (each tube's, ~0.4 s each), one a worker. Both extras (fea,
explore) are in the test extra: in CI these tests run, never skip."""

from __future__ import annotations

import json
import os
import socket
import time

import pytest

from helpers import needs_fea, uniform_design

try:
    import dask.distributed  # noqa: F401
except ImportError:  # pragma: no cover
    if os.environ.get("CI") == "true":
        raise
    pytest.skip("the 'explore' extra (dask[distributed]) is not installed", allow_module_level=True)

from cppr_fab.app.cli import main  # noqa: E402

pytestmark = needs_fea


@pytest.fixture(scope="module")
def cells(tmp_path_factory):
    d = uniform_design(2, section="square", h=1.0, c=1.0)  # both notches share each tube's cell
    p = tmp_path_factory.mktemp("fea") / "two.json"
    p.write_text(json.dumps(d))
    return str(p)


def _children() -> list:
    """This process's live children but multiprocessing's resource tracker: one per interpreter, shared
    by whatever starts processes in it, ending with it (in the CLI: with the command)."""
    import psutil

    out = []
    for c in psutil.Process().children(recursive=True):
        try:
            if c.status() != psutil.STATUS_ZOMBIE and "multiprocessing.resource_tracker" not in " ".join(c.cmdline()):
                out.append(c)
        except psutil.NoSuchProcess:
            continue
    return out


def test_cells_on_a_two_worker_cluster_equal_the_serial_run_bit_for_bit(cells, capsys):
    assert main(["fea", cells, "--all", "--no-fine", "--json"]) == 0
    serial = json.loads(capsys.readouterr().out)
    before = {c.pid for c in _children()}
    assert main(["fea", cells, "--all", "--no-fine", "--json", "--workers", "2"]) == 0
    cluster = json.loads(capsys.readouterr().out)
    assert cluster == serial  # every float compared with ==: identical bits
    assert [r["notch"] for r in cluster["notches"]] == [1, 2]
    t0 = time.monotonic()
    while {c.pid for c in _children()} - before and time.monotonic() - t0 < 10:
        time.sleep(0.1)  # the cluster's worker processes are closed with the command
    assert {c.pid for c in _children()} - before == set()


def test_the_fig5_study_hands_every_point_in_row_order_to_the_mapper():
    # the study's plumbing on a recording mapper (the cells' own numbers on a cluster: the test above)
    from cppr_fab.fea.study import FIG5_CONFIGS, FIG5_G, fig5_study

    got = fig5_study(fine=False, mapper=lambda fn, items: [(fn.keywords, x) for x in items])
    assert got == [({"fine": False}, (h, c, g)) for h, c in FIG5_CONFIGS for g in FIG5_G]


@pytest.mark.parametrize("study", [False, True])
def test_an_unreachable_scheduler_exits_2_naming_it(study, cells, monkeypatch, capsys, tmp_path):
    from cppr_fab.app import dask_engine

    monkeypatch.setattr(dask_engine, "CONNECT_TIMEOUT_S", 1)  # the 10 s of the command, shortened for CI
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        address = f"tcp://127.0.0.1:{s.getsockname()[1]}"
    argv = ["--study", "fig5"] if study else [cells, "--all"]
    t0 = time.monotonic()
    assert main(["fea", *argv, "--scheduler", address, "-o", str(tmp_path / "o")]) == 2
    assert time.monotonic() - t0 < 15
    assert address in capsys.readouterr().err and not (tmp_path / "o").exists()


@pytest.mark.parametrize("argv, field", [(["--workers", "-1"], "--workers"),
                                         (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "--workers")])
def test_bad_engine_options_exit_2_naming_them(argv, field, cells, capsys):
    assert main(["fea", cells, *argv]) == 2
    assert field in capsys.readouterr().err
