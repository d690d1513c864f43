"""``cppr-fab explore`` on Dask: the local cluster gives the serial rows bit for bit and leaves no
process behind; a real scheduler with two worker processes survives losing one; a killed run
resumes with only what is missing; an unreachable scheduler is bad input.

The extra ``explore`` is in the test extra: in CI these tests run, never skip."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from helpers import ROOT, template


def _need_extra():
    try:
        import dask.distributed  # noqa: F401
        import optuna  # noqa: F401
        import pyarrow  # noqa: F401
    except ImportError:  # pragma: no cover
        if os.environ.get("CI") == "true":
            raise
        pytest.skip("the 'explore' extra (dask[distributed], pyarrow, optuna) is not installed")


_need_extra()

from cppr_fab.app.cli import main  # noqa: E402
from cppr_fab.app.explore_eval import candidate_design, design_hash  # noqa: E402
from cppr_fab.app.explore_results import read_rows  # noqa: E402
from cppr_fab.app.explore_samplers import candidates  # noqa: E402
from cppr_fab.app.space_file import parse_space  # noqa: E402

ENV = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1"}


def _space(tmp_path, count: int) -> tuple[str, set[str]]:
    """Table I's notch table with c and the base length varied (no design method: ~0.07 s a candidate)."""
    data = {"name": "t1", "base": template("table1_nitinol"),
            "variables": {"notches.c": {"range": [3.0, 3.5]}, "base_length": {"range": [6.0, 14.0]}},
            "sampler": {"type": "sobol", "count": count, "seed": 2},
            "objectives": [{"path": "workspace.reach_mm"}, {"path": "workspace.area_mm2"}], "workspace_samples": 256}
    p = tmp_path / "space.json"
    p.write_text(json.dumps(data))
    s = parse_space(data)
    return str(p), {design_hash(candidate_design(s.base, v)) for v in candidates(s)}


def _cli(*argv, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "cppr_fab", *map(str, argv)], env=ENV, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _session_alive(sid: int) -> list[int]:
    """Processes still in session ``sid`` (the CLI started its own: every worker it made is in it)."""
    import psutil

    out = []
    for p in psutil.process_iter():
        try:
            if os.getsid(p.pid) == sid and p.status() != psutil.STATUS_ZOMBIE:
                out.append(p.pid)
        except (ProcessLookupError, psutil.NoSuchProcess, PermissionError):
            continue
    return out


def _wait_for(pred, timeout: float, what: str):
    t0 = time.monotonic()
    while not pred():
        if time.monotonic() - t0 > timeout:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.1)


def test_local_cluster_rows_equal_serial_rows_bit_for_bit_and_no_process_remains(tmp_path):
    space, hashes = _space(tmp_path, 48)
    assert main(["explore", space, "-o", str(tmp_path / "serial"), "--workers", "0", "-q"]) == 0
    proc = _cli("explore", space, "-o", tmp_path / "cluster", "--workers", "2", "-q")
    out, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    time.sleep(0.5)  # the session's last worker reaped by init, if it was still exiting
    assert _session_alive(proc.pid) == []
    a = sorted(read_rows(tmp_path / "serial" / "results.parquet"), key=lambda r: r["index"])
    b = sorted(read_rows(tmp_path / "cluster" / "results.parquet"), key=lambda r: r["index"])
    assert len(a) == 48 and {r["hash"] for r in a} == hashes
    assert a == b  # every float compared with ==: identical bits (no NaN can hide: missing values are None)
    assert sorted(os.listdir(tmp_path / "serial" / "pareto")) == sorted(os.listdir(tmp_path / "cluster" / "pareto"))


def test_a_real_scheduler_loses_a_worker_and_every_candidate_is_evaluated_once(tmp_path):
    from dask.distributed import Client

    space, hashes = _space(tmp_path, 120)
    sfile = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                               "--port", "0", "--no-dashboard", "--scheduler-file", str(sfile)], env=ENV,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        _wait_for(sfile.exists, 60, "the scheduler file")
        time.sleep(0.2)
        address = json.loads(sfile.read_text())["address"]
        for _ in range(2):
            procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads",
                                           "1", "--no-nanny", "--no-dashboard"], env=ENV,
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with Client(address, timeout="30s") as c:
            c.wait_for_workers(2, timeout=120)
        run = _cli("explore", space, "-o", tmp_path / "o", "--scheduler", address, "--batch", "2", "-q")
        parts = tmp_path / "o" / "results.parquet"
        _wait_for(lambda: any(parts.glob("part-*.parquet")) or run.poll() is not None, 300, "the first rows")
        assert run.poll() is None, "the run ended before a worker could be killed"
        procs[1].kill()  # one worker dies mid-run; its tasks go to the other
        procs[1].wait()
        out, err = run.communicate(timeout=600)
        assert run.returncode == 0, err
        rows = read_rows(parts)
        assert len(rows) == 120 and {r["hash"] for r in rows} == hashes  # each candidate once, none lost
    finally:
        for p in procs:
            p.kill()
            p.wait()


def test_resume_after_a_kill_evaluates_only_what_is_missing(tmp_path):
    space, hashes = _space(tmp_path, 96)
    out = tmp_path / "o"
    parts = out / "results.parquet"
    run = _cli("explore", space, "-o", out, "--workers", "1", "-q")
    _wait_for(lambda: any(parts.glob("part-*.parquet")) or run.poll() is not None, 300, "the first rows")
    assert run.poll() is None, "the run ended before it could be stopped"
    run.send_signal(signal.SIGTERM)
    _, err = run.communicate(timeout=120)
    assert run.returncode == 143, err
    time.sleep(0.5)
    assert _session_alive(run.pid) == []  # the local cluster closed on the way out
    before = read_rows(parts)
    kept = {r["hash"] for r in before}
    assert 0 < len(kept) < 96 and len(before) == len(kept)
    first_new = max(int(p.stem.split("-")[1]) for p in parts.glob("part-*.parquet")) + 1
    assert main(["explore", space, "-o", str(out), "--workers", "0", "--resume", "-q"]) == 0
    new = [r for p in sorted(parts.glob("part-*.parquet")) if int(p.stem.split("-")[1]) >= first_new
           for r in __import__("pyarrow.parquet").parquet.read_table(p).to_pylist()]
    assert {r["hash"] for r in new} == hashes - kept and len(new) == 96 - len(kept)
    rows = read_rows(parts)
    assert len(rows) == 96 and {r["hash"] for r in rows} == hashes
    # without --resume an existing result set is refused, nothing changed
    assert main(["explore", space, "-o", str(out), "--workers", "0", "-q"]) == 2


def test_an_unreachable_scheduler_exits_2_naming_it_and_writes_nothing(tmp_path, capsys):
    import socket

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    space, _ = _space(tmp_path, 4)
    t0 = time.monotonic()
    address = f"tcp://127.0.0.1:{port}"
    assert main(["explore", space, "-o", str(tmp_path / "o"), "--scheduler", address]) == 2
    assert time.monotonic() - t0 < 30  # the 10 s connect timeout, plus the client's own start-up
    assert address in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_nsga2_runs_are_repeatable_through_the_command(tmp_path):
    data = {"name": "t1", "base": template("table1_nitinol"),
            "variables": {"notches.c": {"range": [3.0, 3.5]}, "base_length": {"range": [6.0, 14.0]}},
            "sampler": {"type": "nsga2", "trials": 12, "population": 4, "seed": 3},
            "objectives": [{"path": "workspace.reach_mm"}, {"path": "workspace.area_mm2", "goal": "min"}],
            "workspace_samples": 128}
    p = tmp_path / "space.json"
    p.write_text(json.dumps(data))
    runs = []
    for k in range(2):
        assert main(["explore", str(p), "-o", str(tmp_path / f"o{k}"), "--workers", "0", "-q"]) == 0
        runs.append(sorted(read_rows(tmp_path / f"o{k}" / "results.parquet"), key=lambda r: r["index"]))
    assert runs[0] == runs[1] and 0 < len(runs[0]) <= 12


def test_the_local_cluster_s_workers_run_without_the_statistical_profiler():
    """Nothing reads the profiler without a dashboard; it sampled every task's stack under the GIL
    (7-10 % of a worker's evaluation, bench/bench_explore.py). The setting reaches the worker
    processes, and the command's own config is left as it was."""
    import dask

    from cppr_fab.app.dask_engine import open_client

    before = dask.config.get("distributed.worker.profile.enabled")
    stack, client = open_client(None, 1)
    with stack:
        got = client.run(lambda: __import__("dask").config.get("distributed.worker.profile.enabled"))
    assert list(got.values()) == [False]
    assert dask.config.get("distributed.worker.profile.enabled") == before
