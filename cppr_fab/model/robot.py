"""A robot of nested tube pairs (paper Sec. V; multisegment.md): its values and their resolution.

Segment k (k = 1 proximal, outermost) is a tube pair described by a single-segment
:class:`~cppr_fab.model.values.Design` whose ``base_length`` is the centreline arc length from the
robot base (the proximal end of segment 1's outer tube) to its notch 1, so every tube's own
coordinate z is the arc length from the robot base. A single-segment design is a robot of one
segment: :func:`robot_of` wraps it, and every single-segment function is reused unchanged.

Resolving a robot resolves each segment exactly as a single-segment design (the paper's method
for targets), then designs the transmission patterns of segments 2 … m through the bending
regions of the segments before them, and builds each segment's coupled moment balance (eq 7 with
the transmission tubes' stiffness, multisegment.md). Units: mm, N, N/mm², rad.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from cppr_fab.model import as_built
from cppr_fab.model import mechanics as mech
from cppr_fab.model import transmission as tx
from cppr_fab.model.design import Resolved, resolve
from cppr_fab.model.errors import InfeasibleDesign, Problem
from cppr_fab.model.sections import uncut_section
from cppr_fab.model.values import Design


@dataclass(frozen=True)
class Segment:
    """One tube pair of a robot: its single-segment design and (k ≥ 2) its transmission spec."""

    design: Design
    transmission: tx.TransmissionSpec | None = None


@dataclass(frozen=True)
class Robot:
    """Segments proximal first; ``z0_range`` (mm) the base translation range when given."""

    name: str
    segments: tuple[Segment, ...]
    z0_range: tuple[float, float] | None = None
    lumen_min: float | None = None
    extras: dict = field(default_factory=dict)

    @property
    def m(self) -> int:
        return len(self.segments)


def robot_of(design: Design) -> Robot:
    """The robot of one segment that a single-segment design is."""
    return Robot(name=design.name, segments=(Segment(design=design),))


# --------------------------------------------------------------------------- resolved robot


@dataclass(frozen=True)
class ResolvedSegment:
    """A segment with its notch table, joint range and coupled mechanics.

    ``pairs`` includes the stiffness of every later segment's tubes in its notches (``EI_t``);
    ``pairs_free`` is the same without them (the single-segment model). ``q_range`` (mm) is the
    checks' actuation range. ``pattern``: this segment's transmission (None for segment 1).
    """

    resolved: Resolved
    pairs: mech.NotchPairs
    pairs_free: mech.NotchPairs
    q_range: tuple[float, float]
    pattern: tx.Pattern | None = None
    pattern_rule: tuple[str, str] = ("", "")  # what decided the outer / inner cut
    couplings: tuple["Coupling", ...] = ()
    as_built: "as_built.AsBuilt | None" = None  # the design's calibration block (None: none, the paper's model)

    @property
    def design(self) -> Design:
        return self.resolved.design

    @property
    def bend_start(self) -> float:
        """Arc length of notch 1's base from the robot base, mm."""
        return self.design.base_length

    @property
    def bend_end(self) -> float:
        """Arc length of the end of the last rigid section from the robot base, mm."""
        return self.design.base_length + self.design.notches.segment_length()


@dataclass(frozen=True)
class Coupling:
    """A later segment k's tubes in this segment's notches (multisegment.md, coupling).

    Each of segment k's two tubes adds, in notch j, the harmonic mean of its local E I over the
    notch's span (length ℓ_j along the later tubes, below), given where its own cuts fall in that
    span: (E I)_eff,j = ℓ_j / ∫ ds / E I(s). The harmonic mean, not the plain mean, because a
    transmission tube is a separate tube in this segment's bore, held to the centreline by contact
    but not bonded: over one notch it carries one moment M (no contact force is needed inside the
    notch while its own bending stays within the radial gap), takes the curvature M / E I(s) at
    each s, and is held only to the notch's total turn κ_j ℓ_j — compliances in series. In the
    Sec. V template at segment 1's largest curvature that bending strays at most 0.015 mm from the
    notch's arc, against a 0.1 mm radial gap. A plain mean would hold for a tube bonded to the pair
    (forced to κ_j at every s). A notch holds a non-integer number of pattern periods (7.3 mm
    against 2 mm there), so its mean differs from one period's (:func:`transmission.tube_response`)
    by −9 … +16 % in the soft directions; the cut positions decide it.

    Where the cuts fall: segment k's outer tube is fixed against this segment (both outer tubes
    start at the robot base) and its inner tube slides by −q_k (pulling moves it toward the base).
    The later tubes run along the centreline, whose length over notch i is l_i (eq 10), so in their
    arc length notch j spans [z_j + Σ_{i<j}(l_i − h_i), … + l_j] (the frames' S_k, multisegment.md):
    up to 0.93 mm further out than z_j at the template's last notch at q₁ = −1.88 mm. That drift is
    tabulated over this segment's q range from the uncoupled pair (q is kinematic, eq 8: there the
    coupling changes κ at a given q by under 2.5 %, the drift by under 0.003 mm) and interpolated.

    ``spans``: (n, 2) each notch's [base, end] at q_i = 0, mm; ``drift_q`` (Q,) and ``drift``
    (Q, n, 2): the spans at those q_i, mm; ``pattern``: segment k's transmission (None: its tubes
    are uncut, ``EI_full`` everywhere); ``tensors``: its outer and inner tubes'
    :func:`transmission.stiffness_tensors`, N·mm²; ``lengths``: (n, k + 1) either tube's
    :func:`transmission.span_lengths` at q = 0; ``EI_full``: both uncut tubes' E I, N·mm².
    """

    k: int
    spans: np.ndarray
    drift_q: np.ndarray
    drift: np.ndarray
    pattern: tx.Pattern | None
    tensors: tuple[np.ndarray, np.ndarray] | None
    lengths: np.ndarray | None
    EI_full: float

    def EI(self, psi, q=None, q_own=None) -> np.ndarray:
        """(m, n) both tubes' stiffness in this segment's notches, N·mm², for m relative bending
        directions ψ (rad, from segment k's first cut axis), segment k's joint ``q`` (m,) mm and this
        segment's ``q_own`` (m,) mm (None: 0). With q or q_own the spans' compliance is computed
        in one pass with the sets last (:func:`transmission.span_compliance`, 10⁶ joint sets)."""
        psi = np.atleast_1d(np.asarray(psi, float))
        if self.pattern is None:
            return np.full((psi.size, self.spans.shape[0]), self.EI_full)
        moved = q_own is not None and np.any(np.asarray(q_own) != 0)
        slid = q is not None and np.any(np.asarray(q) != 0)
        if not (moved or slid):
            return sum(tx.span_stiffness(self.lengths[None], tx.directional_stiffness(t, psi)[:, None, :])
                       for t in self.tensors)
        c, s = np.cos(psi), np.sin(psi)
        cc, cs, ss = c * c, 2.0 * c * s, s * s
        # each tube's transmission.directional_stiffness, (k + 1, m)
        ei = [t[:, 0, 0, None] * cc + t[:, 0, 1, None] * cs + t[:, 1, 1, None] * ss for t in self.tensors]
        if moved:
            a, b = self._spans_sets_last(np.broadcast_to(np.asarray(q_own, float), psi.shape))
        else:
            a, b = (np.repeat(self.spans[:, e, None], psi.size, axis=1) for e in (0, 1))
        inner = -np.broadcast_to(np.asarray(q, float), psi.shape) if slid else 0.0  # its cuts slide
        L = b - a
        return sum(L / tx.span_compliance(self.pattern, e, a, b, shift) for e, shift in zip(ei, (0.0, inner))).T

    def spans_at(self, q_own: np.ndarray) -> np.ndarray:
        """(m, n, 2) the notch spans at this segment's q (m,) mm: the drift table interpolated
        linearly (held at its ends), mm."""
        qs = self.drift_q
        if qs.size == 1:
            return np.broadcast_to(self.drift[0], (q_own.size,) + self.drift.shape[1:])
        x = np.clip(q_own, qs[0], qs[-1])
        i = np.clip(np.searchsorted(qs, x, side="right") - 1, 0, qs.size - 2)
        w = ((x - qs[i]) / (qs[i + 1] - qs[i]))[:, None, None]
        return (1.0 - w) * self.drift[i] + w * self.drift[i + 1]

    def _spans_sets_last(self, q_own: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`spans_at` as the bases and the ends (n, m), sets last (:func:`transmission.span_compliance`)."""
        qs = self.drift_q
        table = np.ascontiguousarray(self.drift.transpose(2, 1, 0))  # (2, n, Q)
        if qs.size == 1:
            return tuple(np.repeat(table[e, :, :1], q_own.size, axis=1) for e in (0, 1))
        x = np.clip(q_own, qs[0], qs[-1])
        i = np.clip(np.searchsorted(qs, x, side="right") - 1, 0, qs.size - 2)
        w = (x - qs[i]) / (qs[i + 1] - qs[i])
        return tuple((1.0 - w) * np.take(table[e], i, axis=1) + w * np.take(table[e], i + 1, axis=1) for e in (0, 1))

    def extremes(self) -> tuple[np.ndarray, np.ndarray]:
        """(n,) the least and the largest stiffness over bending directions (1° steps) at q_k = 0, N·mm²."""
        e = self.EI(tx.DIRECTIONS)
        return e.min(axis=0), e.max(axis=0)


@dataclass(frozen=True)
class ResolvedRobot:
    robot: Robot
    segments: tuple[ResolvedSegment, ...]

    @property
    def m(self) -> int:
        return len(self.segments)


def robot_from_resolved(resolved: Resolved) -> ResolvedRobot:
    """The one-segment resolved robot of an already resolved single-segment design."""
    p = mech.notch_pairs(resolved.design)
    seg = ResolvedSegment(resolved=resolved, pairs=p, pairs_free=p, q_range=actuation_range(resolved),
                          as_built=as_built.block_terms(resolved.design))
    return ResolvedRobot(robot=robot_of(resolved.design), segments=(seg,))


def actuation_range(resolved: Resolved) -> tuple[float, float]:
    """(q_min, q_max) in mm, the checks' range and each segment's joint limits: ``design.actuation``
    values when given; else q_max = the design point ``resolved.q`` and q_min = the push at which
    the peak strain reaches ε_FS (0 for one notch, which cannot be pushed)."""
    d = resolved.design
    q_max = d.actuation.q_max if d.actuation.q_max is not None else float(resolved.q)
    if d.actuation.q_min is not None:
        q_min = d.actuation.q_min
    else:
        p = mech.notch_pairs(d)
        if p.n < 2:
            q_min = 0.0
        else:
            q_min = q_at_strain(p, d.strain_design, -1)
    return float(q_min), float(q_max)


def q_at_strain(p: mech.NotchPairs, strain: float, direction: int) -> float:
    """Actuation q (mm) at which the peak edge strain of ``p`` reaches ``strain``, pulling (``direction``
    +1) or pushing (−1): the tension of :func:`mech.tension_at_strain` turned into q."""
    return float(mech.state_from_tension(p, [mech.tension_at_strain(p, strain, direction)]).q[0])


def _kappa_max(pairs: mech.NotchPairs, q_range: tuple[float, float]) -> float:
    """Largest |κ| (1/mm) of a segment over its actuation range (κ is monotone in q: the ends)."""
    q = np.array([v for v in q_range if v != 0.0] or [0.0])
    return float(np.abs(mech.solve_q(pairs, q).kappa).max())


def _uncut_EI(design: Design) -> float:
    return sum(t.E * float(uncut_section(t.section).I) for t in (design.outer, design.inner))


def _pattern(k: int, seg: Segment, resolved: Resolved, q_range, before: list[ResolvedSegment],
             kappa_max: float) -> tuple[tx.Pattern, tuple[str, str]]:
    """Design segment k's transmission through the bending regions of ``before`` (module doc)."""
    spec = seg.transmission or tx.TransmissionSpec()
    d = resolved.design
    margin = spec.margin if spec.margin is not None else 1.0 + max(abs(q_range[0]), abs(q_range[1]))
    start = min(s.bend_start for s in before) - margin
    end = max(s.bend_end for s in before) + margin
    pitch = spec.h + spec.gap
    n = int(np.ceil((end - start + spec.gap) / pitch - 1e-9))
    field_ = f"segments[{k}].transmission"
    if start < 0:
        raise InfeasibleDesign(Problem(f"{field_}.margin", f"the transmission would start {-start:.4g} mm before "
                                       "the robot base; lengthen segment 1's base_length or reduce the margin", margin))
    # the stiffness budget: share_max of the softest notch of any segment it runs through, split
    # between the two tubes in proportion to their uncut stiffness
    EI_min = min(float(np.min(s.pairs_free.EI_o + s.pairs_free.EI_i)) for s in before)
    eps = spec.strain_limit if spec.strain_limit is not None else d.strain_design
    cuts, rules = [], []
    for tube, given in ((d.outer, spec.g_outer), (d.inner, spec.g_inner)):
        name = "outer" if tube is d.outer else "inner"
        if given is not None:
            deepest = tx.deepest_cut(tube, d.cut)
            if not 0.0 <= float(given) <= deepest:
                raise InfeasibleDesign(Problem(f"{field_}.g_{name}", f"segment {k + 1}'s {name} tube takes a "
                                               f"transmission cut of 0 (uncut) to {deepest:.6g} mm, the deepest that "
                                               "leaves each bridge one wall thick", float(given)))
            cuts.append(float(given))
            rules.append("design file")
            continue
        share = tube.E * float(uncut_section(tube.section).I) / _uncut_EI(d)
        try:
            g, rule = tx.design_cut(tube, d.cut, spec.h, spec.gap, spec.step, kappa_max, eps,
                                    spec.share_max * EI_min * share)
        except ValueError as e:
            raise InfeasibleDesign(Problem(field_, f"segment {k + 1}'s {name} tube: {e}")) from None
        cuts.append(g)
        rules.append(rule)
    return (tx.Pattern(s_start=start, h=spec.h, gap=spec.gap, step=spec.step, n=n, g_outer=cuts[0],
                       g_inner=cuts[1], cut=d.cut), (rules[0], rules[1]))


def _couplings(seg_i: Design, pairs: mech.NotchPairs, q_range, later) -> tuple[Coupling, ...]:
    """The later segments' couplings in segment i's notches (:class:`Coupling`), its notch spans
    tabulated at 17 q per side of 0 over ``q_range`` (mm) from the uncoupled ``pairs``."""
    z = np.asarray(seg_i.notches.z_bases(seg_i.base_length))
    spans = np.stack([z, z + pairs.h], axis=1)
    # within what the model reaches (q < Σh; a one-notch segment is not pushed): np.interp holds the
    # table's ends beyond it, where forward kinematics refuses anyway
    lo, hi = (q_range[0] if pairs.n > 1 else 0.0), min(q_range[1], 0.999 * float(np.sum(pairs.h)))
    qs = np.unique(np.concatenate([np.linspace(min(lo, 0.0), 0.0, 17), np.linspace(0.0, max(hi, 0.0), 17)]))
    l = mech.solve_q(pairs, qs).l  # (Q, n) eq 10
    start = z + np.concatenate([np.zeros((qs.size, 1)), np.cumsum(l - pairs.h, axis=1)[:, :-1]], axis=1)
    drift = np.stack([start, start + l], axis=-1)
    out = []
    for k, d, pat in later:
        common = dict(k=k, spans=spans, drift_q=qs, drift=drift, EI_full=_uncut_EI(d))
        if pat is None:
            out.append(Coupling(pattern=None, tensors=None, lengths=None, **common))
            continue
        tensors = tuple(tx.stiffness_tensors(t, pat.cut, g, pat.step)
                        for t, g in ((d.outer, pat.g_outer), (d.inner, pat.g_inner)))
        out.append(Coupling(pattern=pat, tensors=tensors, lengths=tx.span_lengths(pat, spans[:, 0], spans[:, 1]),
                            **common))
    return tuple(out)


def _coupled(pairs: mech.NotchPairs, couplings: tuple[Coupling, ...]) -> mech.NotchPairs:
    """Pair i's notch pairs with every later segment's tubes in each notch's stiffest direction
    (EI_t, (n,)): the conservative value for tension, buckling and the reported design point."""
    if not couplings:
        return pairs
    EI_t = sum(c.extremes()[1] for c in couplings)
    return dataclasses.replace(pairs, EI_t=np.asarray(EI_t, float))


def pairs_at(seg: ResolvedSegment, i: int, theta: np.ndarray, q: np.ndarray | None = None) -> mech.NotchPairs:
    """Segment i's notch pairs for m joint sets with rotations ``theta`` (m, K), rad, and pushes
    ``q`` (m, K), mm (None: every q = 0): the later segments' transmission stiffness in the bending
    direction and over the cuts each set gives (EI_t (m, n)). Pair i bends in the plane at θ_i;
    pair k's pattern cut axis is at θ_k, so ψ = θ_i − θ_k; pair k's inner tube slides by −q_k and
    pair i's notches drift with q_i (:class:`Coupling`)."""
    if not seg.couplings:
        return seg.pairs
    EI_t = sum(c.EI(theta[:, i] - theta[:, c.k], None if q is None else q[:, c.k], None if q is None else q[:, i])
               for c in seg.couplings)
    return dataclasses.replace(seg.pairs_free, EI_t=EI_t)


def resolve_robot(robot: Robot, iterations: int = 2) -> ResolvedRobot:
    """Resolve every segment, design the transmissions and couple the moment balances.

    The transmissions are designed at the earlier segments' largest curvature over their actuation
    range; that curvature depends on the transmissions' stiffness, so design and coupling are
    repeated ``iterations`` times (the second pass changes the cuts by well under 1 %).
    """
    res = [resolve(s.design) for s in robot.segments]
    qr = [actuation_range(r) for r in res]
    free = [mech.notch_pairs(r.design) for r in res]
    segs = [ResolvedSegment(resolved=r, pairs=p, pairs_free=p, q_range=q, as_built=as_built.block_terms(r.design))
            for r, p, q in zip(res, free, qr)]
    for _ in range(iterations if robot.m > 1 else 0):
        out = [segs[0]]
        for k in range(1, robot.m):
            kmax = max(_kappa_max(s.pairs, s.q_range) for s in segs[:k])
            pat, rule = _pattern(k, robot.segments[k], res[k], qr[k], segs[:k], kmax)
            out.append(dataclasses.replace(segs[k], pattern=pat, pattern_rule=rule))
        later = [(k, s.design, s.pattern) for k, s in enumerate(out)]
        segs = []
        for i, s in enumerate(out):
            cp = _couplings(s.design, s.pairs_free, s.q_range, later[i + 1:])
            segs.append(dataclasses.replace(s, couplings=cp, pairs=_coupled(s.pairs_free, cp)))
    return ResolvedRobot(robot=robot, segments=tuple(segs))


# --------------------------------------------------------------------------- coupling report


def coupling_report(rr: ResolvedRobot) -> list[dict]:
    """Per segment: the transmission stiffness share and what the coupling costs at the design point.

    ``kappa_change_share``: the largest |κ_coupled − κ_free| / max|κ_free| over the notches at the
    segment's design q (q is kinematic, eq 8, so the shape changes little); ``tau_increase_share``:
    the extra tension needed for the same q; ``kappa_loss_same_tau``: the curvature lost if the same
    tension were applied instead (the cost against ignoring the transmission).
    """
    out = []
    for s in rr.segments:
        p, f = s.pairs, s.pairs_free
        row = {"share_max": 0.0, "share_min": 0.0, "kappa_change_share": 0.0, "tau_increase_share": 0.0,
               "kappa_loss_same_tau": 0.0}
        if p.EI_t is not None:
            soft = sum(c.extremes()[0] for c in s.couplings)
            q = [s.resolved.q]
            c, u = mech.solve_q(p, q), mech.solve_q(f, q)
            kc, ku = c.kappa[0], u.kappa[0]
            at_tau = mech.state_from_tension(p, u.tau).kappa[0]
            row = {
                "share_max": float(np.max(p.EI_t / (p.EI_o + p.EI_i))),
                "share_min": float(np.max(soft / (p.EI_o + p.EI_i))),
                "kappa_change_share": float(np.max(np.abs(kc - ku)) / np.max(np.abs(ku))),
                "tau_increase_share": float(c.tau[0] / u.tau[0] - 1.0),
                "kappa_loss_same_tau": float(1.0 - np.sum(at_tau * f.h) / np.sum(ku * f.h)),
            }
        out.append(row)
    return out


def transmission_strain(rr: ResolvedRobot, k: int) -> tuple[float, float]:
    """Peak strain of segment k's transmission (outer, inner tube) at the largest curvature of the
    segments it runs through, over their actuation ranges (coupled)."""
    s = rr.segments[k]
    pat = s.pattern
    kmax = max(_kappa_max(e.pairs, e.q_range) for e in rr.segments[:k])
    return tuple(float(tx.tube_response(t, pat.cut, g, pat.h, pat.gap, pat.step).strain_per_kappa.max() * kmax)
                 for t, g in ((s.design.outer, pat.g_outer), (s.design.inner, pat.g_inner)))
