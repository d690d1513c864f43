"""Load capacity of a multi-segment robot along its tip frame (docs/loads.md, "Robots": capacity).

For a tip force f·u (u a unit direction, N per unit of f) on top of a ``base`` case (gravity), the
capacity is the largest f ≥ 0 before the first limit of :mod:`checks.load_capacity`, evaluated on
every segment with that segment's own design (its ε_FS and ε_max, its tubes' sections) by
:func:`checks.load_capacity.ratios` on the robot's response (:mod:`model.robot_response`: the
loaded in-plane state of each pair, its loaded τ, the peak strain per notch in plane + out of
plane). A limit's ratio for the robot is the largest over its segments. The limits:

* ``strain_design`` (warning), ``strain_max``, ``buckling`` (a notch's Euler load with the pair's
  loaded τ), ``closure`` — :data:`checks.load_capacity.RATIO_LIMITS`;
* ``stability``: the stacked tangent stiffness ∂R/∂X of :func:`model.robot_loads.residual` turns
  singular, det changes sign from its value at f = 0 (the robot buckles in the pairs' planes;
  the ratio 1 − det J(f) / det J(0) reaches 1); as the single pair's, out-of-plane buckling is not
  detected;
* ``equilibrium``: :func:`model.robot_loads.solve_x` finds no static state — the last magnitude
  that converged, bracketed by bisection to :data:`checks.load_capacity.EQ_RTOL`.

Search, one scalar magnitude per direction: from a linear estimate (the ratios' slopes at a small
probe load) the magnitude is marched by secant steps on the largest failure ratio (between 1.1× and
2× per step) until a failure ratio reaches 1 or :data:`checks.load_capacity.F_CAP`; then every limit
crossed below that is pinned by the Illinois variant of regula falsi between the stored states around
it. Every solve starts from the converged states nearest its load, extrapolated linearly along the
path (warm start); a march step is kept only when the state at its midpoint confirms it lies on a
smooth path (:meth:`_Path.checked`: no jump to another branch of equilibria), else it is halved. A crossing is accepted when the secant through its bracket puts the root within
:data:`RTOL` of the load, or the bracket is narrower than RTOL of the load. Units: N along the direction.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from scipy.linalg import lu_factor, lu_solve

from cppr_fab.checks import load_capacity as lc
from cppr_fab.model import loads as ld
from cppr_fab.model import robot_loads as rl
from cppr_fab.model import robot_response as rresp
from cppr_fab.model import statics as stx

RTOL = 1e-6  #: a crossing's ratio within this of 1, or its magnitude bracketed to this share
RATIO_LIMITS = lc.RATIO_LIMITS + ("stability",)
_MAX_ROUNDS = 60
_TOL = 1e-11  #: the scaled residual of robot_loads.solve_x
SOFT = lc.SOFT


def ratios(su: rl.Setup, r: rresp.Response) -> dict:
    """Value / limit of every ratio limit of :func:`checks.load_capacity.ratios`, the largest over the
    segments (each with its own design), for one robot response."""
    out: dict = {}
    for i, (seg, st, ch) in enumerate(zip(su.rr.segments, r.states, su.chains)):
        ri = lc.ratios(seg.design, ch, SimpleNamespace(state=st, strain=r.strain[i]))
        for k, v in ri.items():
            out[k] = max(out.get(k, -np.inf), v)
    return out


def _tangent(su: rl.Setup, lo: rl.Loads, x):
    """(sign, log|det|, LU factors) of the exact (complex-step) tangent stiffness ∂R/∂X at x."""
    J = stx.jacobian(lambda X: rl.residual(su, lo, X), x)
    s, ld_ = np.linalg.slogdet(J)
    return float(s), float(ld_), lu_factor(J)


def _chord(su: rl.Setup, lo: rl.Loads, x0, lu, maxit: int = 10):
    """The chord method from x0 with a nearby state's factored tangent stiffness ``lu``: a real
    residual per step instead of Newton's complex-step Jacobian. (x, converged); gives up as soon as
    a step does not halve the residual."""
    x = np.array(x0, float)
    prev = np.inf
    with np.errstate(all="ignore"):
        for _ in range(maxit):
            R = rl.residual(su, lo, x[None])[0]
            err = float(np.max(np.abs(R)))
            if not np.isfinite(err) or err > 0.5 * prev:
                return x, False
            if err <= _TOL:
                return x, True
            x = x - lu_solve(lu, R)
            prev = err
    return x, False


class _Path:
    """Converged states along one direction: ``pts`` a list of (f, x, ratios) sorted by f."""

    def __init__(self, su: rl.Setup, u, base: ld.LoadCase):
        self.su, self.u, self.base = su, np.asarray(u, float), base
        self.pts: list = []
        self.det0 = None
        self.lu: dict = {}  # magnitude -> LU factors of the tangent stiffness there
        self.solves = 0

    def case(self, f: float) -> ld.LoadCase:
        tip = ld.PointLoad(force=tuple(float(v) for v in f * self.u))
        return ld.LoadCase(points=tuple(self.base.points) + (tip,), gravity=self.base.gravity)

    def _start(self, f: float):
        if not self.pts:
            return None
        fs = np.array([p[0] for p in self.pts])
        order = np.argsort(np.abs(fs - f))
        a = self.pts[int(order[0])]
        if len(self.pts) == 1:
            return a[1]
        b = self.pts[int(order[1])]
        return a[1] + (f - a[0]) / (b[0] - a[0]) * (b[1] - a[1])

    def at(self, f: float):
        """Ratios at magnitude f (stored); :data:`SOFT` when a step longer than
        :data:`checks.load_capacity.SHORT` of f from every converged state did not converge (try a
        shorter one); None when there is no static state (the load continuation of
        :func:`robot_loads.solve_x` confirms it)."""
        for p in self.pts:
            if p[0] == f:
                return p[2]
        case = self.case(f)
        lo = rl.loads(self.su, case)
        self.solves += 1
        start = self._start(f)
        x, ok = None, False
        if start is not None:  # the chord method with the nearest state's tangent, then Newton alone
            # (hybr, slow, only in the short-step fallback below)
            x, ok = _chord(self.su, lo, start, self.lu[min(self.lu, key=lambda v: abs(v - f))])
            if not ok:
                x, ok = rl._newton(self.su, lo, start, _TOL)
        if not ok and start is None:  # the first state (the base case): the solve's own continuation
            try:
                x = rl.solve_x(self.su, lo, tol=_TOL)
            except stx.EquilibriumLost:
                return None
        near = min((abs(p[0] - f) for p in self.pts), default=np.inf)
        long = near > lc.SHORT * abs(f)
        if ok and long and len(self.pts) > 1:
            # a converged state farther from the prediction than the prediction is from the nearest
            # converged state left the path (another branch of equilibria): take a shorter step
            x_near = min(self.pts, key=lambda p: abs(p[0] - f))[1]
            if np.max(np.abs(x - start)) > np.max(np.abs(start - x_near)):
                return SOFT
        if not ok and start is not None:
            if long:
                return SOFT
            try:
                x = rl.solve_x(self.su, lo, tol=_TOL, start=start)
            except stx.EquilibriumLost:
                return None
        r = rresp.respond(self.su, case, start=x)
        rat = ratios(self.su, r)
        s, l, self.lu[float(f)] = _tangent(self.su, lo, r.x)
        if self.det0 is None:
            self.det0 = (s, l)
        # 1 − det J(f)/det J(0): 0 at f = 0, 1 where the tangent stiffness is singular
        rat["stability"] = float(1.0 - s * self.det0[0] * np.exp(np.clip(l - self.det0[1], -700.0, 700.0)))
        self.pts.append((float(f), r.x.copy(), rat))
        self.pts.sort(key=lambda p: p[0])
        return rat


    def checked(self, f: float, fl: float):
        """:meth:`at` for a march step from the converged magnitude fl < f, verified to stay on the
        path: the state at the midpoint (solved without f's) and f's must lie on a smooth path — f's
        state within max|x_m − x_l| of the line through x_l and x_m (a second difference no larger
        than the first). Otherwise f's state is dropped (a jump to another branch) and SOFT returned;
        the midpoint stays, so the halved step is free."""
        r = self.at(f)
        if not isinstance(r, dict) or f <= fl:
            return r
        i = next(k for k, p in enumerate(self.pts) if p[0] == f)
        item = self.pts.pop(i)
        m = 0.5 * (fl + f)
        if not isinstance(self.at(m), dict):
            return SOFT
        xl = next(p[1] for p in self.pts if p[0] == fl)
        xm = next(p[1] for p in self.pts if p[0] == m)
        if np.max(np.abs(item[1] - (2 * xm - xl))) <= np.max(np.abs(xm - xl)):
            self.pts.append(item)
            self.pts.sort(key=lambda p: p[0])
            return r
        return SOFT


def _fail_g(r: dict) -> float:
    return max(r[k] for k in lc.FAIL_LIMITS if k in r) - 1.0


def _first_failure(path: _Path, f_lin: float):
    """March to the first failure: (f_lo, f_hi or None, bad) — f_hi the first stored magnitude
    past a failure ratio 1, ``bad`` True when the march ended by equilibrium loss at f_lo."""
    fl, gl = 0.0, _fail_g(path.pts[0][2])
    prev = None
    f = f_lin
    for _ in range(_MAX_ROUNDS):
        f = min(f, lc.F_CAP)
        r = path.checked(f, fl)
        if r is SOFT:  # a step too long, or off the path: halve it
            f = 0.5 * (fl + f)
            continue
        if r is None:  # no static state: bisect between fl and f on solvability
            bad = f
            while bad - fl > lc.EQ_RTOL * bad:
                m = 0.5 * (fl + bad)
                rm = path.at(m)
                if rm is None or rm is SOFT:
                    bad = m
                elif _fail_g(rm) >= 0:
                    return fl, m, False
                else:
                    fl = m
            return fl, None, True
        g = _fail_g(r)
        if g >= 0:
            return fl, f, False
        if f >= lc.F_CAP:
            return f, None, False
        prev, (fl, gl) = (fl, gl), (f, g)
        fp, gp = prev
        step = fl - gl * (fl - fp) / (gl - gp) if gl != gp else 2 * fl
        f = min(max(step, 1.1 * fl), 2.0 * fl)
    return fl, None, False


def _crossing(path: _Path, key: str, f_top: float) -> float:
    """Illinois on ratio_key(f) = 1 between the stored states around its first crossing ≤ f_top."""
    hi = min((p for p in path.pts if p[2][key] >= 1.0 and p[0] <= f_top), key=lambda p: p[0])
    lo = max((p for p in path.pts if p[0] < hi[0]), key=lambda p: p[0])
    (fl, gl), (fh, gh) = (lo[0], lo[2][key] - 1.0), (hi[0], hi[2][key] - 1.0)
    side = 0
    for _ in range(_MAX_ROUNDS):
        if fh - fl <= RTOL * fh:
            break
        f = (fl * gh - fh * gl) / (gh - gl)
        if not fl < f < fh:
            f = 0.5 * (fl + fh)
        r = path.at(f)
        while r is SOFT:  # a step too long: shorten it toward the lower end
            f = 0.5 * (fl + f)
            r = path.at(f)
        if r is None:  # below a converged state in practice never: keep the bracket's top
            break
        g = r[key] - 1.0
        if abs(g) * (fh - fl) <= RTOL * f * abs(gh - gl):  # the secant's distance to the root ≤ RTOL of f
            return f
        if g < 0:
            fl, gl = f, g
            if side == -1:
                gh *= 0.5
            side = -1
        else:
            fh, gh = f, g
            if side == 1:
                gl *= 0.5
            side = 1
    return fh


def capacity(su: rl.Setup, u, base: ld.LoadCase | None = None) -> lc.Capacity:
    """Capacity along the tip force direction ``u`` (3,) (base frame) with ``base`` applied too."""
    base = base if base is not None else ld.LoadCase()
    path = _Path(su, u, base)
    cap, _ = _capacity(path)
    return cap


def _capacity(path: _Path):
    d = tuple(float(v) for v in path.u)
    r0 = path.at(0.0)
    if r0 is None:
        return lc.Capacity(d, {k: 0.0 for k in lc.LIMITS}, 0.0, 0.0, "equilibrium"), path
    limits = {k: (0.0 if r0.get(k, 0.0) >= 1.0 else None) for k in lc.LIMITS}
    if any(limits[k] == 0.0 for k in lc.FAIL_LIMITS):
        g = next(k for k in lc.FAIL_LIMITS if limits[k] == 0.0)
        return lc.Capacity(d, limits, limits["strain_design"], 0.0, g), path
    # linear estimate: the ratios' slopes at a small probe load
    probe = 1e-3
    r1 = path.at(probe)
    f_lin = 1.0
    if isinstance(r1, dict):
        est = [(1.0 - r0[k]) / ((r1[k] - r0[k]) / probe) for k in r0 if k != "strain_design" and r1[k] > r0[k]]
        if est:
            f_lin = min(max(min(est), 2 * probe), lc.F_CAP)
    fl, fh, bad = _first_failure(path, f_lin)
    top = fh if fh is not None else fl

    def first_over(k):
        return min((p[0] for p in path.pts if p[2][k] >= 1.0 and p[0] <= top), default=None)

    best = np.inf  # the lowest failure crossing so far: a limit whose bracket starts above it is not reached
    todo = sorted((k for k in RATIO_LIMITS if limits[k] is None and first_over(k) is not None), key=first_over)
    for k in todo:
        hi = first_over(k)
        if max(p[0] for p in path.pts if p[0] < hi) >= best:
            continue
        limits[k] = _crossing(path, k, top)
        if k in lc.FAIL_LIMITS:
            best = min(best, limits[k])
        limits[k] = float(limits[k])
    if bad:
        limits["equilibrium"] = fl
    fails = {k: v for k, v in limits.items() if k in lc.FAIL_LIMITS and v is not None}
    g = min(fails, key=fails.get) if fails else None
    if g is not None:  # a limit past the governing failure is not reached (the robot has failed)
        limits = {k: (v if v is None or v <= fails[g] else None) for k, v in limits.items()}
    return lc.Capacity(direction=d, limits=limits, warn=limits["strain_design"], fail=fails[g] if g else None,
                       governing=g), path


def tip_axes(su: rl.Setup, base: ld.LoadCase | None = None) -> list[tuple[str, np.ndarray]]:
    """±x, ±y, ±z of the robot's tip frame in the base frame: the last pair's tip frame in the
    in-plane state under ``base`` alone (as the single pair's frame of its state under the base)."""
    base = base if base is not None else ld.LoadCase()
    lo = rl.loads(su, base)
    x = rl.solve_x(su, lo)
    R = rl.frames(su, lo, x[None]).R_tip[-1][0]
    return [(f"{'+' if s > 0 else '-'}{n}", s * R[:, i]) for i, n in enumerate("xyz") for s in (1, -1)]


def tip_frame_capacities(su: rl.Setup, base: ld.LoadCase | None = None) -> list[dict]:
    """The capacity along ±x, ±y, ±z of the robot's tip frame as JSON-ready rows, as :func:`checks.load_capacity.tip_frame_capacities`. Raises
    :class:`statics.EquilibriumLost` when the base case alone has no static state."""
    base = base if base is not None else ld.LoadCase()
    rows = []
    for name, a in tip_axes(su, base):
        c, path = _capacity(_Path(su, a, base))
        rows.append({"direction": name, "vector": a.tolist(), "warn_N": c.warn, "fail_N": c.fail,
                     "governing": c.governing, "limits_N": c.limits, "solves": path.solves})
    return rows
