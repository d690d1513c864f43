"""The robot as built: clearance contact, Coulomb friction, cut-depth offset, modulus ratio and the
pushed first notch, added to the paper's model (Sec. II) — each off by default.

The paper names these as its error sources (Sec. IV-D, VI) and models none of them; every term
here is zero (or the design's own value) by default, and :func:`pairs` / :func:`solve` then return
exactly what :mod:`cppr_fab.model.mechanics` does. Units: mm, N, N/mm², radians.

Terms (docs/as-built.md):

- **Clearance contact** δ_eff ∈ [0, δ] (mm, δ the radial clearance between the tubes): the inner
  tube lies against the outer wall on its backbone side, so its centroid moves by δ_eff away from
  the outer backbone and the backbone separation grows, d → d + sign·δ_eff (eq 3; γ_i → γ_i +
  sign·δ_eff, γ_o unchanged so the centreline of eq 9 stays the outer tube's). The paper: "This
  increases the distance between the backbones … smaller angular displacements for the same
  actuator displacements" (Sec. IV-D), in both directions of travel. For equal notches eq 8 gives
  κ_o = q / (d Σh) exactly, so the curvature loss at a given q is δ_eff / (|d| + δ_eff): check
  C104's number.
- **Cut-depth offset** Δg_o, Δg_i (mm): every cut of that tube is Δg deeper (laser kerf, print
  tolerance; for a radial cut mm of removed arc). Bounded so every cut stays inside its tube's open
  interval (0, g_max) (:func:`cppr_fab.model.sections.cut_limits`).
- **Effective modulus ratio** E_i/E_o: E_i is rescaled so that E_i/E_o takes this value (E_o kept).
  The shape at a given q depends on the ratio only; the tension scales with E_o.
- **Coulomb friction** μ between the tubes, with the direction of travel. The inner tube's tension
  runs along the outer tube's bore like a belt over a drum: where the pair turns by Δθ_j over notch
  j, the normal force between the tubes is N_j = |τ_j| Δθ_j (the capstan, or Euler–Eytelwein, belt
  relation dN = τ dθ, the tension-loss model of tendon-driven continuum robots), and Coulomb
  friction μ N_j opposes the sliding. Integrated over the notch: |τ_{j+1}| = |τ_j| exp(−s μ |Δθ_j|),
  s = +1 moving outward (|q| growing, Pass 1 of Fig. 14: the actuator's tension is lost towards the
  tip) and s = −1 coming back (Pass 2: the tubes slide back, friction holds tension in the distal
  notches). Δθ_j = κ_j l_j = κ_o,j h_j (eqs 9–10 combined). τ_1 is the actuator's tension at notch
  1 (no turning below it). For one q, outward needs a larger |τ_1| than coming back, bends the base
  more and the tip less (the paper's Design 1 remark) — two shapes; with μ = 0 they coincide.
- **Pushed first notch** ρ ∈ [0, 1]: under push (τ < 0) the paper holds notch 1 straight (Sec.
  II-E); with large clearance it bends (Sec. VI, Designs 1 and 5). Notch 1 then takes ρ times the
  curvature eq 7 gives it when free; ρ = 0 is the paper's rule.

Friction or a released first notch is solved as the paper's 1-D root find on tension (Sec. II-E),
here on τ_1 with the notches evaluated base to tip; q(τ_1) is monotone while μ Σ|Δθ| < 1 (outward:
d ln|τ_j| / d ln|τ_1| ≈ 1 − μ Σ_{k<j} |Δθ_k|): a 160° arc turns 2.8 rad, so up to μ ≈ 0.35
(Newton then falls back to a bracketing solver, which needs only a sign change).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from cppr_fab.model import mechanics as mech
from cppr_fab.model.roots import bracket_roots, find_roots
from cppr_fab.model.sections import cut_limits, notch_section
from cppr_fab.model.values import Design

__all__ = ["AsBuilt", "FIELDS", "OUT", "BACK", "pairs", "solve", "tracking", "limits", "radial_clearance",
           "from_block", "to_block", "check", "terms", "block_terms", "model", "segment_state", "describe"]

OUT, BACK = +1, -1  # direction of travel: |q| growing (Pass 1), |q| shrinking (Pass 2)


@dataclass(frozen=True)
class AsBuilt:
    """As-built terms of one segment; the defaults are the paper's model.

    clearance: δ_eff, mm, in [0, radial clearance]; friction: μ in [0, 1]; depth_offset_outer /
    depth_offset_inner: Δg, mm, each cut of that tube deeper by it; modulus_ratio: effective E_i/E_o
    (None: the design's); first_notch_release: ρ in [0, 1].
    """

    clearance: float = 0.0
    friction: float = 0.0
    depth_offset_outer: float = 0.0
    depth_offset_inner: float = 0.0
    modulus_ratio: float | None = None
    first_notch_release: float = 0.0

    @property
    def sequential(self) -> bool:
        """Whether the notches need the base-to-tip solve (friction or a released notch 1)."""
        return self.friction != 0.0 or self.first_notch_release != 0.0


#: design-file key (the ``calibration`` block), AsBuilt field, unit
FIELDS = (("clearance_mm", "clearance", "mm"), ("friction", "friction", ""),
          ("depth_offset_outer_mm", "depth_offset_outer", "mm"), ("depth_offset_inner_mm", "depth_offset_inner", "mm"),
          ("modulus_ratio", "modulus_ratio", ""), ("first_notch_release", "first_notch_release", ""))


def from_block(block: dict | None) -> AsBuilt:
    """The AsBuilt terms of a design file's ``calibration`` block (None or {}: the paper's model)."""
    block = block or {}
    return AsBuilt(**{f: block[k] for k, f, _ in FIELDS if block.get(k) is not None})


def to_block(ab: AsBuilt) -> dict:
    """The ``calibration`` block holding ``ab`` (the inverse of :func:`from_block`)."""
    return {k: getattr(ab, f) for k, f, _ in FIELDS if getattr(ab, f) is not None}


def radial_clearance(design: Design) -> float:
    """The radial clearance δ between the inner tube's outline and the outer bore, mm (C101's gap at
    the design's chord: low by at most the chord)."""
    from cppr_fab.model.outline import inner_polygon, min_gap, outer_polygon

    return float(min_gap(outer_polygon(design.inner.section, design.chord_mm),
                         inner_polygon(design.outer.section, design.chord_mm)))


def limits(design: Design) -> dict[str, tuple[float, float]]:
    """Physical bounds of every AsBuilt field for this design (inclusive; depth offsets keep every
    cut inside (0, g_max) by 1e-6 of g_max)."""
    nt = design.notches
    out = {"clearance": (0.0, max(radial_clearance(design), 0.0)), "friction": (0.0, 1.0),
           "first_notch_release": (0.0, 1.0)}
    for tube, key in ((design.outer, "outer"), (design.inner, "inner")):
        g = np.array([getattr(r, f"g_{key}") for r in nt.rows], float)
        _, gmax = cut_limits(tube.section, design.cut)
        margin = 1e-6 * gmax
        out[f"depth_offset_{key}"] = (margin - float(g.min()), gmax - margin - float(g.max()))
    r0 = design.inner.E / design.outer.E
    out["modulus_ratio"] = (r0 / 10.0, r0 * 10.0)
    return out


def check(design: Design, ab: AsBuilt) -> list[tuple[str, float, tuple[float, float]]]:
    """The fields of ``ab`` outside :func:`limits` (field, value, (lo, hi)); empty when all are inside."""
    bad = []
    for f, (lo, hi) in limits(design).items():
        v = getattr(ab, f)
        if v is not None and not (np.isfinite(v) and lo <= v <= hi):
            bad.append((f, v, (lo, hi)))
    return bad


def pairs(design: Design, ab: AsBuilt, base: mech.NotchPairs | None = None) -> mech.NotchPairs:
    """The notch pairs of the robot as built (``base``: the design's, e.g. with a robot's coupling).

    Nominal terms return ``base`` itself (the same object), so today's numbers are unchanged.
    """
    p = mech.notch_pairs(design) if base is None else base
    if ab.depth_offset_outer or ab.depth_offset_inner:
        nt = design.notches
        g_o = np.array([r.g_outer for r in nt.rows], float) + ab.depth_offset_outer
        g_i = np.array([r.g_inner for r in nt.rows], float) + ab.depth_offset_inner
        q = mech.pairs_from_sections(h=p.h, c=p.c, sign=p.sign, so=notch_section(design.outer.section, design.cut, g_o),
                                     si=notch_section(design.inner.section, design.cut, g_i), E_o=p.E_o, E_i=p.E_i)
        p = dataclasses.replace(q, EI_t=p.EI_t)
    if ab.modulus_ratio is not None and ab.modulus_ratio != p.E_i / p.E_o:
        E_i = ab.modulus_ratio * p.E_o
        p = dataclasses.replace(p, E_i=E_i, EI_i=E_i * p.I_i)
    if ab.clearance:
        shift = p.sign * ab.clearance
        p = dataclasses.replace(p, gamma_i=p.gamma_i + shift, d=p.d + shift)
    return p


def _column(p: mech.NotchPairs, j: int, rows=None) -> mech.NotchPairs:
    """Notch j alone, as one-notch pairs; a per-q transmission stiffness (EI_t (m, n), a robot's
    coupling for m joint sets) keeps the ``rows`` (indices into m; None: all) of its column j."""
    change = {f.name: getattr(p, f.name)[j:j + 1] for f in dataclasses.fields(p)
              if isinstance(getattr(p, f.name), np.ndarray) and np.ndim(getattr(p, f.name)) == 1}
    if p.EI_t is not None and np.ndim(p.EI_t) == 2:
        e = p.EI_t if rows is None else p.EI_t[np.asarray(rows).astype(int)]
        change["EI_t"] = e[:, j:j + 1]
    return dataclasses.replace(p, **change)


def _kappa_sequential(cols, tau1: np.ndarray, mu_s: np.ndarray, release: float):
    """κ_o (k, n) with the tension carried base to tip, |τ_{j+1}| = |τ_j| exp(−s μ κ_o,j h_j), and
    ∂κ_o/∂τ_1 (k, n), by carrying ∂τ_j/∂τ_1 along (chain rule through eq 7's ∂κ_o/∂τ)."""
    t = np.array(tau1, float)
    dt = np.ones_like(t)
    ko = np.empty((t.size, len(cols)))
    dko = np.empty_like(ko)
    for j, c in enumerate(cols):
        k = mech.kappa_o_from_tension(c, t)[:, 0]
        dk = mech.dkappa_o_dtension(c, k[:, None])[:, 0] * dt
        if j == 0:
            held = np.where(t < 0, release, 1.0)  # pushing: notch 1 blocked (ρ = 0) or partly released
            k, dk = held * k, held * dk
        ko[:, j], dko[:, j] = k, dk
        f = np.exp(-mu_s * np.abs(k) * c.h[0])
        dt = f * (dt - t * mu_s * np.sign(k) * c.h[0] * dk)
        t = t * f
    return ko, dko


def _frictionless_tau(p: mech.NotchPairs, q: np.ndarray, rows) -> np.ndarray:
    """τ of the paper's model at q[rows] (its own rows of a per-q EI_t), N."""
    if p.EI_t is not None and np.ndim(p.EI_t) == 2:
        p = dataclasses.replace(p, EI_t=p.EI_t[rows])
    return mech.solve_q(p, q[rows]).tau


def _state(p: mech.NotchPairs, tau1: np.ndarray, ko: np.ndarray) -> mech.State:
    k = mech.centreline_kappa(p, ko)
    return mech.State(q=ko @ (p.d * p.h), tau=tau1, kappa_o=ko, kappa_i=mech.inner_kappa(p, ko), kappa=k,
                      l=p.h / (1.0 - p.gamma_o * k))


def solve(p: mech.NotchPairs, q, ab: AsBuilt = AsBuilt(), direction=OUT, tau0=None) -> mech.State:
    """The equilibrium at each q (mm, (m,)) moving in ``direction`` (OUT/BACK, scalar or (m,)).

    ``p`` are the as-built pairs (:func:`pairs`). Without friction and release this is
    :func:`mechanics.solve_q` itself; otherwise a 1-D root find on the actuator tension τ_1 (N),
    bracketed from the frictionless root. ``State.tau`` is τ_1. ``tau0`` (m,): Newton's start instead
    of the frictionless root (a nearby solution, e.g. the last one of a fit). Raises ValueError for q
    the model cannot reach.
    """
    q = np.atleast_1d(np.asarray(q, float))
    if not ab.sequential:
        return mech.solve_q(p, q)
    if np.any(q >= np.sum(p.h)):
        raise ValueError(f"q = {q.max():.6g} mm is beyond the pull limit Σh = {np.sum(p.h):.6g} mm")
    if p.n == 1 and ab.first_notch_release == 0 and np.any(q < 0):
        raise ValueError("a one-notch segment cannot be pushed: notch 1 is blocked for q < 0")
    per_q = p.EI_t is not None and np.ndim(p.EI_t) == 2
    if per_q and p.EI_t.shape[0] != q.size:
        raise ValueError(f"per-q transmission stiffness has {p.EI_t.shape[0]} rows for {q.size} q")

    def columns(rows=None):
        return [_column(p, j, rows if per_q else None) for j in range(p.n)]

    cols = columns()
    mu_s = ab.friction * np.broadcast_to(np.asarray(direction, float), q.shape)
    w = p.d * p.h

    def excess(tau, q, mu_s, rows):  # scipy's elementwise solvers pass the unconverged rows only
        return _kappa_sequential(columns(rows), tau, mu_s, ab.first_notch_release)[0] @ w - q

    tau = np.zeros_like(q)
    live = q != 0
    if live.any():
        ql, ml = q[live], mu_s[live]
        idx = np.flatnonzero(live).astype(float)
        cl = columns(idx)
        if tau0 is not None and np.all(np.sign(tau0[live]) == np.sign(ql)):
            t = np.array(tau0[live], float)
        else:
            t = _frictionless_tau(p, q, live) if p.n > 1 else ql / np.sum(w)  # Newton from the frictionless root
        tol = 1e-12 * np.maximum(np.abs(ql), 1e-3)
        for _ in range(40):
            ko, dko = _kappa_sequential(cl, t, ml, ab.first_notch_release)
            r, slope = ko @ w - ql, dko @ w
            done = np.abs(r) <= tol
            if done.all():
                break
            t = np.where(done | (slope <= 0), t, t - r / np.where(slope > 0, slope, 1.0))
        bad = ~(np.isfinite(t) & (np.abs(excess(t, ql, ml, idx)) <= tol))
        if bad.any():  # not converged: bracket from the frictionless root and solve there
            t0 = _frictionless_tau(p, q, idx[bad].astype(int)) if p.n > 1 else ql[bad] / np.sum(w)
            t0 = np.where(t0 == 0, np.sign(ql[bad]) * 1e-9, t0)
            lo, hi = np.minimum(0.5 * t0, 2 * t0), np.maximum(0.5 * t0, 2 * t0)
            xmin, xmax = np.where(ql[bad] > 0, 0.0, -np.inf), np.where(ql[bad] > 0, np.inf, 0.0)
            args = (ql[bad], ml[bad], idx[bad])
            lo, hi = bracket_roots(excess, lo, hi, xmin=xmin, xmax=xmax, args=args)
            t[bad] = find_roots(excess, lo, hi, args=args)
        tau[live] = t
    return _state(p, tau, _kappa_sequential(cols, tau, mu_s, ab.first_notch_release)[0])


def tracking(design: Design, q, ab: AsBuilt = AsBuilt(), direction=OUT, base: mech.NotchPairs | None = None):
    """Tracking points (:class:`cppr_fab.model.tracking.Tracking`) of the robot as built at each q."""
    from cppr_fab.model.tracking import Tracking, robot_length

    q = np.atleast_1d(np.asarray(q, dtype=np.float64))
    p = pairs(design, ab, base)
    sh = mech.shape(p, solve(p, q, ab, direction), design.tip_length)
    for name, a in (("x", sh.x), ("z", sh.z), ("angle", sh.theta)):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"tracking: non-finite {name} at q = {q.tolist()}")
    return Tracking(q=q, x=sh.x, z=sh.z, angle=sh.theta, length=robot_length(design))


def terms(design: Design) -> AsBuilt:
    """The AsBuilt terms of a design's ``calibration`` block, each checked against :func:`limits`
    (DesignError naming ``calibration.<key>`` and the allowed range otherwise)."""
    from cppr_fab.model.errors import DesignError, Problem

    if not design.extras.get("calibration"):
        return AsBuilt()
    t = from_block(design.extras.get("calibration"))
    key = {f: k for k, f, _ in FIELDS}
    bad = check(design, t)
    if bad:
        raise DesignError([Problem(f"calibration.{key[f]}", f"must be within [{lo:.6g}, {hi:.6g}] for this design "
                                   "(docs/as-built.md)", v) for f, v, (lo, hi) in bad])
    return t


def model(design: Design, direction="out"):
    """(pairs, solve) of a design as its ``calibration`` block builds it: ``solve(q)`` is the state at
    q (mm, (m,)) moving ``direction`` ("out" / "back" or OUT / BACK); without a block, the paper's model."""
    t = terms(design)
    s = {"out": OUT, "back": BACK}.get(direction, direction)
    p = pairs(design, t)
    return p, lambda q: solve(p, q, t, s)


def block_terms(design: Design) -> AsBuilt | None:
    """:func:`terms` of a design with a ``calibration`` block, None without one (a robot segment's
    kinematics then take the paper's code path unchanged)."""
    return terms(design) if design.extras.get("calibration") else None


def segment_state(design: Design, terms_: AsBuilt, p: mech.NotchPairs, q, direction=OUT):
    """(pairs, state) of a robot segment as built at its joint values q (m,), mm: ``p`` the
    segment's (coupled) pairs for those joint sets (:func:`cppr_fab.model.robot.pairs_at`)."""
    pa = pairs(design, terms_, p)
    return pa, solve(pa, q, terms_, direction)


def describe(t: AsBuilt) -> str:
    """One line naming the terms that are on, with units, e.g. "δ_eff = 0.3 mm, μ = 0.1"; "every
    term off (the paper's model)" when none is."""
    sym = {"clearance": ("δ_eff", " mm"), "friction": ("μ", ""), "depth_offset_outer": ("Δg_outer", " mm"),
           "depth_offset_inner": ("Δg_inner", " mm"), "modulus_ratio": ("E_i/E_o", ""),
           "first_notch_release": ("ρ (pushed notch 1)", "")}
    on = [f"{sym[f][0]} = {getattr(t, f):.6g}{sym[f][1]}" for _, f, _ in FIELDS
          if getattr(t, f) is not None and getattr(t, f) != 0.0]
    return ", ".join(on) if on else "every term off (the paper's model)"
