"""Candidates of a :class:`~cppr_fab.app.space_file.Space`: the full grid, scrambled Sobol and Latin
hypercube points (``scipy.stats.qmc``, seeded), and Optuna's NSGA-II (seeded, ask/tell).

A candidate is a dict variable path → value (a float, an integer ``target.n``, or a choice: the
tube pair itself). Points u ∈ [0, 1)^d map to values as: a range lo + u (hi − lo); an integer range
lo + ⌊u (hi − lo + 1)⌋; choices the ⌊u k⌋-th of k. Same space and seed, same candidates, in order.
"""

from __future__ import annotations

import itertools
import math
from typing import Any, Iterator

import numpy as np

from cppr_fab.app.space_file import Space, Variable


def _grid_values(v: Variable) -> list:
    if v.kind == "choices":
        return list(v.choices)
    if v.kind == "integer":
        return list(range(int(v.lo), int(v.hi) + 1))
    return [float(x) for x in np.linspace(v.lo, v.hi, v.steps)]


def iter_grid(space: Space) -> Iterator[dict[str, Any]]:
    """Every combination, the first variable slowest (``itertools.product`` order), one at a time."""
    axes = [_grid_values(v) for v in space.variables]
    paths = [v.path for v in space.variables]
    for combo in itertools.product(*axes):
        yield dict(zip(paths, combo))


def grid(space: Space) -> list[dict[str, Any]]:
    """:func:`iter_grid` as a list."""
    return list(iter_grid(space))


def from_unit(space: Space, u: np.ndarray) -> dict[str, Any]:
    """The candidate at the point u (d,) of the unit cube (module docstring)."""
    out = {}
    for v, x in zip(space.variables, u):
        x = float(min(max(x, 0.0), math.nextafter(1.0, 0.0)))
        if v.kind == "choices":
            out[v.path] = v.choices[int(x * len(v.choices))]
        elif v.kind == "integer":
            out[v.path] = int(v.lo) + int(x * (int(v.hi) - int(v.lo) + 1))
        else:
            out[v.path] = float(v.lo + x * (v.hi - v.lo))
    return out


def unit_points(space: Space) -> np.ndarray:
    """The (count, d) points of a sobol or lhs sampler in [0, 1)^d, seeded (``sampler.seed``): drawn at
    once (a Latin hypercube stratifies over all of them), 8 d bytes a candidate."""
    import warnings

    from scipy.stats import qmc

    s = space.sampler
    d = len(space.variables)
    rng = np.random.default_rng(s["seed"])
    engine = qmc.Sobol(d, scramble=True, rng=rng) if s["type"] == "sobol" else qmc.LatinHypercube(d, rng=rng)
    with warnings.catch_warnings():  # Sobol's balance note for counts that are not powers of two
        warnings.simplefilter("ignore", UserWarning)
        return engine.random(s["count"])


def quasi_random(space: Space) -> list[dict[str, Any]]:
    """``count`` scrambled Sobol or Latin-hypercube points, seeded (``sampler.seed``)."""
    return [from_unit(space, row) for row in unit_points(space)]


def count(space: Space) -> int:
    """How many candidates a grid, sobol or lhs sampler gives."""
    if space.sampler["type"] == "grid":
        return math.prod(v.size for v in space.variables)
    return int(space.sampler["count"])


def iter_candidates(space: Space) -> Iterator[dict[str, Any]]:
    """The candidates of a grid, sobol or lhs sampler one at a time, in :func:`candidates`' order: no
    list of dicts is held (a quasi-random sampler holds its unit points, :func:`unit_points`)."""
    if space.sampler["type"] == "grid":
        yield from iter_grid(space)
        return
    for row in unit_points(space):
        yield from_unit(space, row)


def candidates(space: Space) -> list[dict[str, Any]]:
    """The candidates of a grid, sobol or lhs sampler (NSGA-II asks :func:`nsga2_study` instead)."""
    return list(iter_candidates(space))


# --------------------------------------------------------------------------- Optuna NSGA-II


def nsga2_study(space: Space):
    """An in-memory Optuna study with a seeded NSGA-II sampler, one direction per objective."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    s = space.sampler
    sampler = optuna.samplers.NSGAIISampler(population_size=s["population"], seed=s["seed"])
    return optuna.create_study(directions=["maximize" if o.goal == "max" else "minimize" for o in space.objectives],
                               sampler=sampler)


def ask(study, space: Space) -> tuple[Any, dict[str, Any]]:
    """One trial and its candidate."""
    trial = study.ask()
    out = {}
    for v in space.variables:
        if v.kind == "choices":
            out[v.path] = v.choices[trial.suggest_categorical(v.path, list(range(len(v.choices))))]
        elif v.kind == "integer":
            out[v.path] = trial.suggest_int(v.path, int(v.lo), int(v.hi))
        else:
            out[v.path] = trial.suggest_float(v.path, v.lo, v.hi)
    return trial, out


def tell(study, space: Space, trial, row: dict) -> None:
    """Report a row to the study: its objectives, and as NSGA-II's constraints (Optuna's
    ``Trial.set_constraint``, > 0 violated) the count of failed checks and each space constraint's
    relative violation (:meth:`~cppr_fab.app.space_file.Constraint.violation`), so that an infeasible
    candidate ranks behind every feasible one and a less infeasible one before a more infeasible one;
    a candidate that could not be designed (no objectives) is a failed trial."""
    import optuna

    values = [row["objectives"].get(o.path) for o in space.objectives]
    if any(v is None for v in values):
        study.tell(trial, state=optuna.trial.TrialState.FAIL)
        return
    trial.set_constraint("failed_checks", float(len(row["failed"])))
    for c in space.constraints:
        trial.set_constraint(c.path, c.violation(row["objectives"].get(c.path)))
    study.tell(trial, values)
