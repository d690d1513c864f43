"""Inverse kinematics under load: the joints that put the *loaded* tip on a target (docs/loads.md).

Starts from the unloaded answer (:func:`inverse.solve`, its starts, budget and bounds), then
``scipy.optimize.least_squares`` (dogbox, the same joint bounds) on the loaded tip
(:func:`robot_loads.respond`, each solve started from the previous one's unknowns) minus the target
(and the weighted direction error, as :mod:`inverse`). The Jacobian is the unloaded kinematics'
(central differences of one vectorised forward call): the load changes it by the load's share of
the stiffness, so the iteration converges (linearly) without a loaded solve per joint. It stops at
the first point within the tolerance, after at most :data:`MAX_NFEV` loaded solves. Units: mm, rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cppr_fab.model import inverse as ik
from cppr_fab.model import loads as ld
from cppr_fab.model import robot_loads as rl
from cppr_fab.model import robot_response as rresp
from cppr_fab.model import statics as stx
from cppr_fab.model.robot import ResolvedRobot

#: loaded solves per target at most (each ~0.1 s on the two-segment template)
MAX_NFEV = 20
_STEP = 1e-6  # central-difference step of the kinematics' Jacobian, mm or rad (as inverse)


class _Reached(Exception):
    """Raised inside the least-squares callback once the loaded tip is within the tolerance."""


@dataclass(frozen=True)
class LoadedSolution:
    """``solution``: the joints, the loaded tip there and whether it is on target; ``unloaded``:
    the unloaded IK answer it started from; ``response`` the loaded robot at the answer."""

    solution: ik.Solution
    unloaded: ik.Solution
    response: rresp.Response
    loaded_solves: int


def solve(rr: ResolvedRobot, target, case: ld.LoadCase, direction=None, tol: float = ik.TOL_MM,
          k: int = stx.DEFAULT_K, actuator_stiffness: float | None = None) -> LoadedSolution:
    """Joints within their limits that put the loaded tip at ``target`` (module docstring).
    Raises :class:`statics.EquilibriumLost` when the robot holds no static state under ``case`` at
    the unloaded answer; ValueError as :func:`inverse.solve` and :func:`robot_loads.loads`."""
    from scipy.optimize import least_squares

    un = ik.solve(rr, target, direction, tol=tol)
    pr = ik._Problem(rr, target, direction)
    x0 = np.empty(len(pr.lo))
    if pr.free_z0:
        x0[0] = un.z0
    x0[pr.o::2], x0[pr.o + 1::2] = un.q, un.theta
    x0 = np.clip(x0, pr.lo, pr.hi)
    n = x0.size
    eye = np.eye(n) * _STEP
    memo: dict = {"start": None, "count": 0, "best": None}

    def respond(x):
        j = pr.joints(x)
        su = rl.setup(rr, float(j.z0[0]), j.q[0], j.theta[0], k=k, actuator_stiffness=actuator_stiffness)
        r = rresp.respond(su, case, start=memo["start"])
        memo["start"] = r.x
        memo["count"] += 1
        return r

    def residual(r):
        out = r.tip - pr.target
        if pr.dir is not None:
            out = np.concatenate([out, pr.weight * (r.direction - pr.dir)])
        return out

    r0 = respond(x0)  # EquilibriumLost here: no static state at the start
    memo["best"] = (float(residual(r0) @ residual(r0)), x0.copy(), r0)
    last = {"r": residual(r0)}

    def fun(x):
        try:
            r = respond(x)
        except (stx.EquilibriumLost, ValueError):
            return 10.0 * last["r"] + 1.0  # no static state (or q out of the model) there: a worse point
        res = residual(r)
        cost = float(res @ res)
        if cost < memo["best"][0]:
            memo["best"] = (cost, x.copy(), r)
        last["r"] = res
        if reached(res):
            raise _Reached  # on target: no further loaded solves
        return res

    def jac(x):
        R, _ = pr.residuals(np.concatenate([x + eye, x - eye]))
        return ((R[:n] - R[n:]) / (2 * _STEP)).T

    def reached(res) -> bool:
        return bool(np.linalg.norm(res[:3]) <= tol and (pr.dir is None or np.linalg.norm(res[3:]) <= tol))

    if not reached(residual(r0)):
        try:
            least_squares(fun, x0, jac=jac, bounds=(pr.lo, pr.hi), method="dogbox", xtol=1e-14, ftol=1e-12,
                          gtol=1e-14, max_nfev=MAX_NFEV)
        except _Reached:
            pass
    _, x, r = memo["best"]
    res = residual(r)
    j = pr.joints(x)
    theta = np.mod(j.theta[0] + np.pi, 2 * np.pi) - np.pi
    theta = np.where(theta == -np.pi, np.pi, theta)
    dir_err = None
    if pr.dir is not None:
        dir_err = float(2 * np.arcsin(min(1.0, float(np.linalg.norm(r.direction - pr.dir)) / 2)))
    sol = ik.Solution(z0=float(j.z0[0]), q=j.q[0].copy(), theta=theta, tip=r.tip.copy(), direction=r.direction.copy(),
                      residual_mm=float(np.linalg.norm(res[:3])), direction_error_rad=dir_err, reachable=reached(res),
                      tol_mm=tol, beyond_reach=un.beyond_reach, evaluations=memo["count"])
    return LoadedSolution(solution=sol, unloaded=un, response=r, loaded_solves=memo["count"])
