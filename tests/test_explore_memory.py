"""``cppr-fab explore``'s memory does not grow with the candidate count beyond its compact arrays
(issue #22: "memory of the command <= 1 GB whatever the candidate count").

The per-candidate work (the design's digest, the evaluation) is replaced by a stand-in of pure
arithmetic on the variables, so that a grid of tens of thousands of candidates runs in seconds in
this process (``--workers 0``); everything else is the command's own code: the lazy grid, the digest
array, the rows' flattening, the Summary, the part files, the front, the figure, explore.md.
tracemalloc traces Python's allocations (numpy's arrays included; not pyarrow's C++ pool, which a
part file's write frees again).
"""

from __future__ import annotations

import hashlib
import json
import tracemalloc

import pyarrow.parquet as pq
from hypothesis import given, settings, strategies as st

from cppr_fab.app import explore_eval
from cppr_fab.app.cli import main
from cppr_fab.app.explore_eval import OBJECTIVES
from cppr_fab.app.explore_results import pareto_front
from cppr_fab.app.explore_summary import Summary
from cppr_fab.app.space_file import parse_space
from helpers import template

#: bytes a candidate may add to the command's peak. Measured (docs/benchmarks.md): ~25 B while the
#: rows stream (the 32-byte digests, freed once the Summary's 8 (k + 1) + 2 bytes are allocated) and
#: ~210 B while the figure is drawn (matplotlib's copies of a feasible point in its scatter, the
#: largest share); the rows kept per candidate before (a dict of ~0.9 KB) would exceed it 3 times
PER_CANDIDATE_BYTES = 300
#: candidate counts compared: tracemalloc slows the command's per-row Python ~3x; these keep the
#: test near 5 s while the growth measured (~0.6 MB) stays well above the peak's noise (~10 kB)
N_SMALL, N_LARGE = 1_000, 4_000


def _digest(base, values) -> bytes:
    return hashlib.sha256(repr(sorted(values.items())).encode()).digest()


def _evaluate_batch(base, batch, region, samples, costly=frozenset()):
    """Rows as :func:`explore_eval.evaluate_batch` gives them, from arithmetic on (c, base_length):
    every 7th a failed check, the reach x + y and the peak strain 1 / (x + y), so one front member."""
    rows = []
    for i, v in batch:
        x, y = v["notches.c"], v["base_length"]
        fail = i % 7 == 0
        obj = dict.fromkeys(OBJECTIVES)
        obj.update({"workspace.reach_mm": x + y, "q_range.peak_strain": 1.0 / (x + y)})
        rows.append({"index": i, "hash": _digest(base, v).hex(), "status": "fail" if fail else "pass",
                     "failed": ["M1"] if fail else [], "warned": [], "problem": None, "objectives": obj})
    return rows


def _peak(tmp_path, steps_c: int, steps_l: int, trace: bool = True) -> tuple[int, object]:
    space = {"name": "mem", "base": template("table1_nitinol"),
             "variables": {"notches.c": {"range": [3.0, 3.5], "steps": steps_c},
                           "base_length": {"range": [5.0, 15.0], "steps": steps_l}},
             "sampler": {"type": "grid"}, "workspace_samples": 256,
             "objectives": [{"path": "workspace.reach_mm"}, {"path": "q_range.peak_strain", "goal": "min"}]}
    p = tmp_path / f"space{steps_c}.json"
    p.write_text(json.dumps(space))
    out = tmp_path / f"o{steps_c}"
    if not trace:
        assert main(["explore", str(p), "-o", str(out), "--workers", "0", "-q"]) == 0
        return 0, out
    tracemalloc.start()
    try:
        assert main(["explore", str(p), "-o", str(out), "--workers", "0", "-q"]) == 0
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return peak, out


def test_the_commands_peak_memory_grows_by_compact_arrays_only(tmp_path, monkeypatch):
    monkeypatch.setattr(explore_eval, "candidate_digest", _digest)
    monkeypatch.setattr(explore_eval, "evaluate_batch", _evaluate_batch)
    _peak(tmp_path, 2, 5, trace=False)  # the imports and matplotlib's caches, before any tracing
    small, _ = _peak(tmp_path, N_SMALL // 50, 50)
    large, out = _peak(tmp_path, N_LARGE // 50, 50)
    rows = pq.read_table(out / "results.parquet", columns=["index", "status"])
    assert sorted(rows.column("index").to_pylist()) == list(range(N_LARGE))  # every candidate, once
    fails = len(range(0, N_LARGE, 7))
    assert rows.column("status").to_pylist().count("fail") == fails
    assert f"{N_LARGE} candidates ({N_LARGE - fails} pass, {fails} fail)" in (out / "explore.md").read_text()
    best = _digest(None, {"notches.c": 3.5, "base_length": 15.0}).hex()  # the largest reach, the least strain
    assert [p.stem for p in (out / "pareto").glob("*.json")] == [f"mem-{best[:12]}"]
    per = (large - small) / (N_LARGE - N_SMALL)
    print(f"peak {small / 1e6:.2f} MB at {N_SMALL}, {large / 1e6:.2f} MB at {N_LARGE}: {per:.0f} B a candidate")
    assert per < PER_CANDIDATE_BYTES, per


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 4), st.integers(0, 4), st.sampled_from(["pass", "warn", "fail", "invalid"])),
                min_size=1, max_size=40), st.randoms(use_true_random=False))
def test_the_summarys_front_built_row_by_row_is_the_brute_force_front_of_all(points, rnd):
    """Rows arriving in any order (as Dask returns them) give the non-dominated set of them all, equal
    vectors the lowest hash, and the counts explore.md prints."""
    s = parse_space({"name": "t1", "base": template("table1_nitinol"), "variables": {"notches.c": {"range": [3.0, 3.5]}},
                     "sampler": {"type": "grid"}, "objectives": [{"path": "workspace.reach_mm"},
                                                                 {"path": "q_range.peak_strain", "goal": "min"}]})
    hashes = [f"{k:04d}" for k in range(len(points))]
    rnd.shuffle(hashes)
    rows = [{"index": k, "hash": h, "status": st_, "failed": ["M1"] if st_ == "fail" else [],
             "obj.workspace.reach_mm": None if st_ == "invalid" else float(a),
             "obj.q_range.peak_strain": None if st_ == "invalid" else float(b)}
            for k, (h, (a, b, st_)) in enumerate(zip(hashes, points))]
    ok = {r["hash"]: (r["obj.workspace.reach_mm"], -r["obj.q_range.peak_strain"]) for r in rows
          if r["status"] in ("pass", "warn")}
    want = {h for h, v in ok.items()  # brute force: nothing beats it, nothing equal has a lower hash
            if not any(all(x >= y for x, y in zip(w, v)) and (w != v or g < h) for g, w in ok.items())}
    summary = Summary(s, len(rows))
    order = list(range(len(rows)))
    rnd.shuffle(order)
    for k in order:
        summary.add(k, rows[k])
    assert {r["hash"] for r in summary.front()} == want
    assert summary.front() == pareto_front(s, rows)  # the same order too
    assert summary.feasible == len(ok) and summary.rows == len(rows)
    assert summary.codes["M1"] == sum(p[2] == "fail" for p in points)
    assert summary.designed == sum(p[2] != "invalid" for p in points)
    values, index = summary.points()  # in place order, whatever the arrival order
    assert list(index) == [r["index"] for r in rows if r["hash"] in ok]
    want_values = [[r["obj.workspace.reach_mm"], r["obj.q_range.peak_strain"]] for r in rows if r["hash"] in ok]
    assert values.tolist() == want_values
