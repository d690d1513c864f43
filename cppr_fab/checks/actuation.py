"""The actuation range and the sweep of equilibria over it that the checks, report and figures share.

One vectorised solve of the model (:mod:`cppr_fab.model.mechanics`) at densely sampled actuations
q (mm); the range comes from the design file or, by default, from the design point and the push at
which the peak strain reaches ε_FS. Pure, no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cppr_fab.checks.rules import DEFAULT_SETTINGS, CheckSettings, fmt
from cppr_fab.model import mechanics as mech
from cppr_fab.model.design import Resolved
from cppr_fab.model.robot import actuation_range, q_at_strain  # noqa: F401 (re-exported: the range is the joint limit too)


@dataclass(frozen=True)
class Sweep:
    """Equilibria sampled densely over the actuation range (what the checks and figures use).

    ``q_min``/``q_max`` are the requested range (:func:`actuation_range`), ``q_lo``/``q_hi`` the range
    evaluated (clipped to what the model can reach; ``notes`` say why). ``q`` (m,) is sorted and
    includes both ends and 0 when inside; ``state`` (m, n), ``strain`` (m, n, 4), ``shape`` (m, n + 1).
    """

    q_min: float
    q_max: float
    q_lo: float
    q_hi: float
    notes: tuple[str, ...]
    pairs: mech.NotchPairs
    q: np.ndarray
    state: mech.State
    strain: np.ndarray
    shape: mech.Shape
    #: with a calibration block: the sweep of the design as cut (the fabrication and fit checks'),
    #: this one being the robot as built (:func:`as_built_sweep`); None without a block
    nominal: "Sweep | None" = None

    def at(self, q: float) -> int:
        """Index of the sample nearest ``q``."""
        return int(np.argmin(np.abs(self.q - q)))


def sweep(resolved: Resolved, samples: int = DEFAULT_SETTINGS.q_samples,
          settings: CheckSettings = DEFAULT_SETTINGS, q_range: tuple[float, float] | None = None) -> Sweep:
    """Solve the model at ``samples`` actuation values over the range (one vectorised solve).

    ``q_range``: :func:`actuation_range` of ``resolved`` when the caller has it (a robot segment's
    joint limits), so its push solve is not repeated."""
    d = resolved.design
    p = mech.notch_pairs(d)
    q_min, q_max = actuation_range(resolved) if q_range is None else q_range
    lo, hi = min(q_min, q_max), max(q_min, q_max)
    notes = []
    if q_min > q_max:
        notes.append(f"q_min = {fmt(q_min)} mm is above q_max = {fmt(q_max)} mm; evaluated as "
                     f"[{fmt(lo)}, {fmt(hi)}] mm")
    q_sup = float(np.sum(p.h))
    if hi >= q_sup:
        notes.append(f"pull q = {fmt(hi)} mm is at or beyond the model's limit Σh = {fmt(q_sup)} mm; evaluated up to "
                     f"{fmt(settings.pull_reach * q_sup)} mm")
        hi = settings.pull_reach * q_sup
        lo = min(lo, hi)
    if p.n < 2 and lo < 0:
        notes.append(f"a one-notch segment cannot be pushed (notch 1 is blocked for q < 0); push q = {fmt(lo)} mm "
                     "not evaluated")
        lo = 0.0
        hi = max(hi, 0.0)
    grid = np.linspace(lo, hi, max(int(samples), 2))
    if lo < 0 < hi:
        grid = np.append(grid, 0.0)
    q = np.unique(grid)
    state = mech.solve_q(p, q)
    sw = Sweep(q_min=q_min, q_max=q_max, q_lo=float(lo), q_hi=float(hi), notes=tuple(notes), pairs=p, q=q,
               state=state, strain=mech.edge_strains(p, state), shape=mech.shape(p, state, d.tip_length))
    return sw if not d.extras.get("calibration") else as_built_sweep(d, sw)


def as_built_sweep(d, sw: Sweep) -> Sweep:
    """The sweep of the robot as built (the design's calibration block, docs/as-built.md) over the
    same q, moving outward (Pass 1: from rest out to each end of the range); with friction the
    strain is, per notch and edge, the larger of the outward and return branches (the return
    bends the distal notches more). ``nominal``: ``sw``, the design as cut."""
    from cppr_fab.model import as_built as ab

    t = ab.terms(d)
    p = ab.pairs(d, t, sw.pairs)
    st = ab.solve(p, sw.q, t, ab.OUT)
    strain = mech.edge_strains(p, st)
    if t.friction:
        strain = np.maximum(strain, mech.edge_strains(p, ab.solve(p, sw.q, t, ab.BACK)))
    note = ("as built: " + ab.describe(t) + "; strain, buckling, closure and validity evaluate it moving out"
            + (" (strain: the larger of moving out and back)" if t.friction else "")
            + ", fit and fabrication checks the design as cut")
    return Sweep(q_min=sw.q_min, q_max=sw.q_max, q_lo=sw.q_lo, q_hi=sw.q_hi, notes=sw.notes + (note,), pairs=p,
                 q=sw.q, state=st, strain=strain, shape=mech.shape(p, st, d.tip_length), nominal=sw)


def q_range_to_json(resolved: Resolved, sw: Sweep | None = None) -> dict:
    """The ``q_range`` object of report.json: the range, where it comes from, tensions and tip poses
    at its ends and the peak strain over it (mm, N, rad)."""
    d = resolved.design
    sw = sweep(resolved) if sw is None else sw
    ends = {}
    for key, q in (("min", sw.q_lo), ("max", sw.q_hi)):
        k = sw.at(q)
        ends[key] = {"q": float(sw.q[k]), "tau_N": float(sw.state.tau[k]), "tip_x": float(sw.shape.x[k, -1]),
                     # the robot base frame, as every position reported (docs/frames.md)
                     "tip_z": float(sw.shape.z[k, -1] + d.base_length), "tip_theta": float(sw.shape.theta[k, -1])}
    return {
        "q_min": sw.q_min,
        "q_max": sw.q_max,
        "q_min_source": "design file" if d.actuation.q_min is not None else "push to the design strain limit",
        "q_max_source": "design file" if d.actuation.q_max is not None else "design point",
        "evaluated": [sw.q_lo, sw.q_hi],
        "notes": list(sw.notes),
        "samples": int(sw.q.size),
        "ends": ends,
        "peak_strain": float(sw.strain.max()) if sw.strain.size else 0.0,
    }
