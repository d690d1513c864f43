"""What ``cppr-fab explore``'s outputs need of every candidate, kept in bounded memory
(docs/explore.md, docs/benchmarks.md).

A run's rows go to results.parquet as they arrive; of each, :class:`Summary` keeps only what the
Pareto figure, explore.md's counts and the front need: the objectives of a feasible candidate in a
float64 array, its ``index`` in an int64 array (both at the candidate's place in the sampler's
sequence, so the figure draws them in that order), counters of statuses, failed check codes and
broken constraints, and the full rows of the current non-dominated set only (updated as each row
arrives: :meth:`Summary.add`). That is 8 (k + 1) + 1 bytes a candidate for k objectives, whatever
the rows hold.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from cppr_fab.app.explore_results import _dominates, broken, feasible, pareto_front
from cppr_fab.app.space_file import Space


class Summary:
    """The rows of ``n`` candidate places, added one at a time (each place at most once)."""

    def __init__(self, space: Space, n: int):
        self.space = space
        k = len(space.objectives)
        self.objs = np.full((n, k), np.nan)  # objectives of the feasible candidates with every one
        self.index = np.zeros(n, np.int64)
        self.ok = np.zeros(n, bool)
        self.signs = [1.0 if o.goal == "max" else -1.0 for o in space.objectives]
        self.rows = self.feasible = self.designed = 0
        self.status: Counter = Counter()
        self.codes: Counter = Counter()  # failed checks among all rows
        self.bad_codes: Counter = Counter()  # ... among the infeasible ones
        self.by_con: Counter = Counter()  # broken constraints among the designed rows
        self._front: list[dict] = []
        self._vecs: list[list[float]] = []

    def add(self, place: int, row: dict) -> None:
        """Count a results.parquet row (:func:`~cppr_fab.app.explore_results.flat_row` or read back)
        at its place in the sampler's sequence."""
        space = self.space
        self.rows += 1
        self.status[row["status"]] += 1
        self.codes.update(row["failed"])
        if row["status"] not in ("infeasible", "invalid"):
            self.designed += 1
            self.by_con.update(c.describe() for c in broken(space, row))
        if not feasible(space, row):
            self.bad_codes.update(row["failed"])
            return
        self.feasible += 1
        vals = [row[f"obj.{o.path}"] for o in space.objectives]
        if any(v is None for v in vals):
            return
        self.ok[place], self.objs[place], self.index[place] = True, vals, row["index"]
        v = [s * x for s, x in zip(self.signs, vals)]
        # a row dominated by a front member, or equal to one of lower hash, is off the front for good;
        # else the front of the members and it is the front of every row so far (any row a member
        # beat is beaten by the new front too: dominance is transitive)
        if any(_dominates(w, v) or (w == v and m["hash"] < row["hash"]) for w, m in zip(self._vecs, self._front)):
            return
        self._front = pareto_front(space, [*self._front, row])
        self._vecs = [[s * m[f"obj.{o.path}"] for s, o in zip(self.signs, space.objectives)] for m in self._front]

    def front(self) -> list[dict]:
        """:func:`~cppr_fab.app.explore_results.pareto_front` of every row added, in its order."""
        return list(self._front)

    def points(self) -> tuple[np.ndarray, np.ndarray]:
        """The feasible candidates' objectives (m, k) and indices (m,) with every objective, in place order."""
        return self.objs[self.ok], self.index[self.ok]
