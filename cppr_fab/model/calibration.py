"""Calibration: the as-built terms (:mod:`cppr_fab.model.as_built`) fitted to tracked notch bases.

Least squares (``scipy.optimize.least_squares``, trust-region reflective within each term's
physical bounds, :func:`as_built.limits`) on the residuals of every notch base's x and z (mm), at
every measured q and direction of travel. Uncertainty from the Jacobian J at the solution
(Gauss–Newton): covariance C = (JᵀJ)⁻¹ s², s² = Σr² / (N − p) with N residuals and p parameters,
95 % interval ± t_{0.975, N−p} √C_kk, correlations C_kl / √(C_kk C_ll). A pair with |corr| > 0.95,
or a J whose columns are (numerically) dependent, is named: the data cannot tell those terms apart.

The RMS numbers are the paper's shape error (Sec. IV-C), one per configuration, as a share of L.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from cppr_fab.model import as_built as ab
from cppr_fab.model import mechanics as mech
from cppr_fab.model.tracking import rms_shape_error, robot_length
from cppr_fab.model.values import Design

__all__ = ["PARAMETERS", "Data", "Fit", "model_bases", "fit", "holdout", "held_pairs", "CORRELATION_LIMIT"]

#: fit name → the AsBuilt fields it sets (depth_offset: the same Δg for both tubes, one kerf)
PARAMETERS = {
    "clearance": ("clearance",),
    "friction": ("friction",),
    "depth_offset": ("depth_offset_outer", "depth_offset_inner"),
    "depth_offset_outer": ("depth_offset_outer",),
    "depth_offset_inner": ("depth_offset_inner",),
    "modulus_ratio": ("modulus_ratio",),
    "first_notch_release": ("first_notch_release",),
}
UNITS = {"clearance": "mm", "friction": "", "depth_offset": "mm", "depth_offset_outer": "mm",
         "depth_offset_inner": "mm", "modulus_ratio": "", "first_notch_release": ""}
#: typical size of each term (least_squares' x_scale): a depth error is tens of µm (kerf, print
#: tolerance), a clearance tenths of mm; the trust region moves each term in these units, so a
#: near-degenerate pair (clearance and depth offset both lengthen d) is walked along its valley
#: from the clearance side instead of into a section's kink (a cut crossing the bore's far wall)
SCALE = {"clearance": 0.1, "friction": 0.05, "depth_offset": 0.02, "depth_offset_outer": 0.02,
         "depth_offset_inner": 0.02, "modulus_ratio": 0.1, "first_notch_release": 0.2}
CORRELATION_LIMIT = 0.95
_SINGULAR = 1e-8  # smallest / largest singular value of the column-normalised J below this: dependent columns


@dataclass(frozen=True)
class Data:
    """Tracked configurations: q (m,) mm, direction (m,) ±1 (as_built.OUT / BACK), bases (m, n, 2)
    the measured notch-base (x, z), mm."""

    q: np.ndarray
    direction: np.ndarray
    bases: np.ndarray

    def subset(self, idx) -> "Data":
        return Data(q=self.q[idx], direction=self.direction[idx], bases=self.bases[idx])


@dataclass(frozen=True)
class Fit:
    """A calibration: fitted values with 95 % half-widths and standard errors, correlations (p, p),
    warnings, the AsBuilt terms, and the RMS shape error per configuration before and after."""

    names: tuple[str, ...]
    values: np.ndarray
    stderr: np.ndarray
    ci95: np.ndarray
    corr: np.ndarray
    warnings: tuple[str, ...]
    as_built: ab.AsBuilt
    rms_before: np.ndarray
    rms_after: np.ndarray
    residual_rms_mm: float
    dof: int
    message: str


def model_bases(design: Design, terms: ab.AsBuilt, q, direction, base: mech.NotchPairs | None = None,
                warm: dict | None = None) -> np.ndarray:
    """Modelled notch-base positions (m, n, 2), mm, of the robot as built at each (q, direction).

    ``warm``: a dict kept across calls; each solve starts from the tensions of the last (a fit
    moves the terms by little, so Newton then needs a step or two).
    """
    p = ab.pairs(design, terms, base)
    st = ab.solve(p, q, terms, direction, None if warm is None else warm.get("tau"))
    if warm is not None:
        warm["tau"] = st.tau
    sh = mech.shape(p, st, design.tip_length)
    return np.stack([sh.x[:, :-1], sh.z[:, :-1]], axis=-1)


def bounds(design: Design, names) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of the fit parameters (as_built.limits; depth_offset: both tubes')."""
    lim = ab.limits(design)
    lo, hi = [], []
    for name in names:
        fields = PARAMETERS[name]
        lo.append(max(lim[f][0] for f in fields))
        hi.append(min(lim[f][1] for f in fields))
    return np.array(lo), np.array(hi)


def _apply(start: ab.AsBuilt, names, x) -> ab.AsBuilt:
    change = {f: float(v) for name, v in zip(names, x) for f in PARAMETERS[name]}
    return dataclasses.replace(start, **change)


def _start_values(design: Design, start: ab.AsBuilt, names) -> np.ndarray:
    out = []
    for name in names:
        v = getattr(start, PARAMETERS[name][0])
        out.append(design.inner.E / design.outer.E if v is None else v)
    return np.array(out, float)


_SECOND = ("depth_offset", "depth_offset_outer", "depth_offset_inner", "modulus_ratio")


def _solve(design, data, names, start, base, meas):
    """scipy's least_squares result for ``names`` from ``start`` (x within :func:`bounds`)."""
    from scipy.optimize import least_squares

    lo, hi = bounds(design, names)
    # from inside the box: trf scales its first trust region by |x0|, so a start on a bound (0) would
    # begin with a vanishing step and stop there
    span = hi - lo
    x0 = np.clip(_start_values(design, start, names), lo + 0.02 * span, hi - 0.02 * span)
    r0 = design.inner.E / design.outer.E
    scale = np.array([SCALE[n] * (r0 if n == "modulus_ratio" else 1.0) for n in names])

    warm: dict = {}

    def residuals(x):
        return model_bases(design, _apply(start, names, x), data.q, data.direction, base, warm).reshape(-1) - meas

    return least_squares(residuals, x0, bounds=(lo, hi), x_scale=scale, method="trf", ftol=1e-12, xtol=1e-12,
                         gtol=1e-12)


def fit(design: Design, data: Data, names, start: ab.AsBuilt = ab.AsBuilt(),
        base: mech.NotchPairs | None = None) -> Fit:
    """Fit the terms ``names`` (keys of :data:`PARAMETERS`) to ``data``; the others stay as ``start``.

    Raises ValueError when the data hold no more residuals than parameters.
    """
    from scipy.special import stdtrit  # Student's t quantile (scipy.stats costs ~1 s to import)

    names = tuple(names)
    unknown = [n for n in names if n not in PARAMETERS]
    if unknown:
        raise ValueError(f"unknown parameter(s) {', '.join(unknown)}; known: {', '.join(PARAMETERS)}")
    n_res = data.bases.size
    if n_res <= len(names):
        raise ValueError(f"{n_res} residuals cannot fit {len(names)} parameter(s): need more than one per parameter")
    base = mech.notch_pairs(design) if base is None else base
    meas = data.bases.reshape(-1)
    # stage 1 without the depth offsets and modulus ratio: they trade against the clearance along a
    # long, nearly flat valley (every one lengthens or stiffens d), which kinks where a cut crosses a
    # corner of the section (a hexagon's); from the clearance side the full fit then stays out of those
    first = tuple(n for n in names if n not in _SECOND)
    given = start
    if first and len(first) < len(names):
        start = _apply(start, first, _solve(design, data, first, start, base, meas).x)
    res = _solve(design, data, names, start, base, meas)
    x, J, r = res.x, res.jac, res.fun
    dof = n_res - len(names)
    s2 = float(r @ r) / dof
    norms = np.linalg.norm(J, axis=0)
    warnings = []
    if np.any(norms == 0):
        dead = [names[k] for k in np.flatnonzero(norms == 0)]
        warnings.append("the data do not depend on " + ", ".join(dead) + " (its column of J is zero)")
    Jn = J / np.where(norms > 0, norms, 1.0)
    _, sv, vt = np.linalg.svd(Jn, full_matrices=False)
    singular = sv[-1] < _SINGULAR * sv[0]
    cov_n = np.linalg.pinv(Jn.T @ Jn)
    cov = cov_n / np.outer(np.where(norms > 0, norms, np.inf), np.where(norms > 0, norms, np.inf)) * s2
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    if singular or np.any(norms == 0):
        se = np.where(norms > 0, se, np.inf)
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    corr[~np.isfinite(corr)] = np.nan
    np.fill_diagonal(corr, 1.0)
    if singular and len(names) > 1:
        v = np.abs(vt[-1])
        which = [names[k] for k in np.argsort(-v)[:2]]
        warnings.append(f"J is singular (singular value ratio {sv[-1] / sv[0]:.1e}): the data cannot tell "
                        f"{which[0]} and {which[1]} apart; their intervals are not meaningful")
        se = np.full_like(se, np.inf) if sv[-1] == 0 else se
    for k in range(len(names)):
        for m in range(k + 1, len(names)):
            if np.isfinite(corr[k, m]) and abs(corr[k, m]) > CORRELATION_LIMIT:
                warnings.append(f"{names[k]} and {names[m]} are correlated (corr = {corr[k, m]:+.3f}): the data "
                                "cannot tell them apart")
    ci95 = stdtrit(dof, 0.975) * se
    lo, hi = bounds(design, names)
    for k, name in enumerate(names):  # e.g. ρ from data without a push: its column of J is round-off
        if norms[k] > 0 and not ci95[k] < hi[k] - lo[k]:
            warnings.append(f"the data do not determine {name}: its 95 % interval (± {ci95[k]:.3g}) is wider than "
                            f"its whole range [{lo[k]:.4g}, {hi[k]:.4g}]")
    terms = _apply(start, names, x)
    L = robot_length(design)
    before = rms_shape_error(data.bases, model_bases(design, given, data.q, data.direction, base), L)
    after = rms_shape_error(data.bases, (r + meas).reshape(data.bases.shape), L)
    return Fit(names=names, values=x, stderr=se, ci95=ci95, corr=corr,
               warnings=tuple(warnings), as_built=terms, rms_before=before, rms_after=after,
               residual_rms_mm=float(np.sqrt(np.mean(r * r))), dof=dof, message=str(res.message))


def holdout(design: Design, data: Data, names, start: ab.AsBuilt = ab.AsBuilt(),
            base: mech.NotchPairs | None = None) -> dict:
    """Fit on every other q (sorted; both passes of a q together) and score the q left out.

    Returns the train and test q values, the fit, and the RMS shape error (share of L) of every test
    configuration before (``start``) and after (the fit).
    """
    qs = np.unique(data.q)
    train_q = qs[0::2]
    train = np.isin(data.q, train_q)
    test = ~train
    if not test.any():
        raise ValueError("a hold-out needs at least two different q")
    f = fit(design, data.subset(train), names, start, base)
    d_test = data.subset(test)
    L = robot_length(design)
    before = rms_shape_error(d_test.bases, model_bases(design, start, d_test.q, d_test.direction, base), L)
    after = rms_shape_error(d_test.bases, model_bases(design, f.as_built, d_test.q, d_test.direction, base), L)
    return {"train_q": train_q, "test_index": np.flatnonzero(test), "fit": f, "rms_before": before,
            "rms_after": after}


def held_pairs(rr, k: int) -> mech.NotchPairs:
    """Segment k's (0-based) coupled notch pairs with every other segment held at q = 0, θ = 0, as a
    lab measures one segment of a robot: the later segments' transmission stiffness in this
    segment's bending plane (:func:`cppr_fab.model.robot.pairs_at`), one value per notch. The drift
    of the notch spans along the transmission with this segment's own q is left out (under 0.003 mm
    in the Sec. V template; :class:`cppr_fab.model.robot.Coupling`)."""
    from cppr_fab.model.robot import pairs_at

    zero = np.zeros((1, rr.m))
    p = pairs_at(rr.segments[k], k, zero, zero)
    if p.EI_t is not None and np.ndim(p.EI_t) == 2:
        p = dataclasses.replace(p, EI_t=np.asarray(p.EI_t[0], float))
    return p
