"""``simulate --joints`` of many joint sets (a .csv or .npy joints file): evaluation in blocks and a
CSV (or JSON-lines) stream of one line per set.

Every set is evaluated before anything is printed, so bad input or a model failure prints nothing
but the message. The model runs on blocks of :data:`BLOCK` sets, so 10⁶ sets need only their
results in memory (≈ 80 MB), not 10⁶ × n arrays; blocks of 1 024, 2 048 and 4 096 sets measured
alike (within the 2-core machine's noise) for 10⁶ sets of the two-segment robot, and one call on
all of 10⁵ sets 1.6–2.3 times slower (CPU time; its temporaries leave the caches). The peak
strain takes the segment's uncoupled pairs: the edge strains (eqs 16–17) use only the curvatures
and the sections' fibres, not the transmission's stiffness.

Output columns (CSV; docs/inputs.md)::

    set,tip_x_mm,tip_y_mm,tip_z_mm,tip_dx,tip_dy,tip_dz,tau1_N,…,tauK_N,peak_strain1,…,peak_strainK,limits

``set`` is the set's index in the file from 0, positions in mm to 1e-6 mm, the tip direction (unit
vector) to 1e-9, tensions in N to 1e-6 N, peak strains to 1e-9, ``limits`` ``ok`` or ``OUTSIDE``
(a joint beyond its segment's actuation range or z0_range). With ``--json``: one JSON object per
line with the same numbers. The numbers are formatted by :func:`fixed` in numpy (``"%.6f" % v``
per number takes 7 s for 10⁶ sets of 12 columns).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cppr_fab.app.input_files import MAX_LISTED, Problems
from cppr_fab.app.joints_file import JointsError, JointSets
from cppr_fab.model.errors import Problem

__all__ = ["BLOCK", "Batch", "evaluate", "fixed", "limits", "refuse_non_finite", "write_csv", "write_jsonl"]

#: Joint sets per model call.
BLOCK = 4096
#: Sets formatted per output write (about 130 bytes each).
_WRITE_ROWS = 1 << 16


@dataclass(frozen=True)
class Batch:
    """Results of m joint sets: tip (m, 3) mm and direction (m, 3) in the robot base frame; tau and
    peak (m, K) each segment's tension, N, and peak strain; within (m,) every joint within its range."""

    tip: np.ndarray
    direction: np.ndarray
    tau: np.ndarray
    peak: np.ndarray
    within: np.ndarray


def limits(rr, z0, q) -> np.ndarray:
    """(m,) True where every joint is within its range (q: the checks' range; z0: z0_range)."""
    ok = np.ones(len(z0), bool)
    for k, s in enumerate(rr.segments):
        ok &= (q[:, k] >= s.q_range[0] - 1e-12) & (q[:, k] <= s.q_range[1] + 1e-12)
    if rr.robot.z0_range is not None:
        ok &= (z0 >= rr.robot.z0_range[0]) & (z0 <= rr.robot.z0_range[1])
    return ok


def evaluate(rr, sets: JointSets) -> Batch:
    """Forward kinematics, tensions and peak strains of every set (bounded by
    :func:`joints_file.check_bounds` first); JointsError naming the sets whose results are not finite."""
    from cppr_fab.model import kinematics as kin
    from cppr_fab.model import mechanics as mech

    z0, q, th = sets.arrays()
    m, K = q.shape
    tip, direction = np.empty((m, 3)), np.empty((m, 3))
    tau, peak = np.empty((m, K)), np.empty((m, K))
    for a in range(0, m, BLOCK):
        b = min(m, a + BLOCK)
        j = kin.joints(z0[a:b], q[a:b], th[a:b])
        try:
            pose = kin.forward(rr, j)
        except ValueError as e:  # the bounds keep q within reach: this is a model failure
            raise JointsError(Problem(f"{sets.source}: sets {a}…{b - 1}", f"the model cannot be solved: {e}")) from None
        tip[a:b], direction[a:b] = pose.tip_position, pose.tip_direction
        for k, (s, st) in enumerate(zip(rr.segments, pose.states)):
            tau[a:b, k] = st.tau
            peak[a:b, k] = mech.peak_strain(s.pairs_free, st)  # edge strains take no transmission term
    refuse_non_finite(sets, [tip, direction, tau, peak])
    return Batch(tip=tip, direction=direction, tau=tau, peak=peak, within=limits(rr, z0, q))


def refuse_non_finite(sets: JointSets, arrays) -> None:
    """JointsError naming the sets (the first 20, and how many more) whose results — arrays of m rows
    of any shape — are not all finite."""
    bad = np.zeros(sets.m, bool)
    for a in arrays:
        bad |= ~np.isfinite(np.asarray(a).reshape(sets.m, -1)).all(axis=1)
    if bad.any():
        problems = Problems()
        for i in np.flatnonzero(bad)[:MAX_LISTED].tolist():
            problems.add(Problem(f"{sets.source}: {sets.where(i, None)}", "the model gives no finite pose for "
                                 "this set"))
        problems.count = int(bad.sum())
        problems.raise_if_any(JointsError)


def fixed(values, decimals: int) -> np.ndarray:
    """(m, W) ASCII bytes of each value written with ``decimals`` decimals (as ``f"{v:.{decimals}f}"``
    up to the last digit's rounding, −0 written as 0), right-aligned in W columns padded with zero
    bytes (removed when the rows are joined). Values must be finite; a column with |v| · 10^decimals
    ≥ 2⁴⁰ (10⁶ mm at 6 decimals; no joint set's result comes near) is written by Python's formatting."""
    v = np.asarray(values, dtype=float)
    scale = 10 ** decimals
    if v.size and not float(np.max(np.abs(v))) * scale < 2.0 ** 40:
        # v · 10^d then carries less than 12 bits below the point (its rounding may cross a tie of the
        # last decimal): Python's formatting, exact (numpy pads "S" strings with zero bytes)
        text = [f"{x:.{decimals}f}" for x in v.tolist()]
        text = [t[1:] if t[0] == "-" and not t.strip("-0.") else t for t in text]  # −0 written as 0
        return np.array(text, dtype="S").view(np.uint8).reshape(v.size, -1)
    r = np.rint(v * scale).astype(np.int64)
    neg = r < 0
    ip, fp = np.divmod(np.abs(r), scale)
    width = len(str(int(ip.max()))) if ip.size else 1
    nd = np.ones(v.shape, np.int64)  # digits of the integer part
    for k in range(1, width):
        nd += ip >= 10 ** k
    out = np.zeros((v.size, 1 + width + (1 + decimals if decimals else 0)), np.uint8)
    for i in range(width):
        power = width - 1 - i
        out[:, 1 + i] = np.where(power < nd, 48 + (ip // 10 ** power) % 10, 0)
    rows = np.flatnonzero(neg)
    out[rows, (width - nd)[rows]] = ord("-")
    if decimals:
        out[:, 1 + width] = ord(".")
        for i in range(decimals):
            out[:, 2 + width + i] = 48 + (fp // 10 ** (decimals - 1 - i)) % 10
    return out


def _text(m: int, text: str) -> np.ndarray:
    return np.broadcast_to(np.frombuffer(text.encode("ascii"), np.uint8), (m, len(text)))


def _join(parts) -> str:
    """The rows of byte-matrix ``parts`` side by side, padding removed, as text."""
    flat = np.concatenate(parts, axis=1).ravel()
    return flat[flat != 0].tobytes().decode("ascii")


def _blocks(batch: Batch):
    m = batch.tip.shape[0]
    for a in range(0, m, _WRITE_ROWS):
        b = min(m, a + _WRITE_ROWS)
        yield a, b


_DECIMALS = {"tip": 6, "direction": 9, "tau": 6, "peak": 9}


def header(K: int) -> str:
    return ",".join(["set", "tip_x_mm", "tip_y_mm", "tip_z_mm", "tip_dx", "tip_dy", "tip_dz"]
                    + [f"tau{k}_N" for k in range(1, K + 1)] + [f"peak_strain{k}" for k in range(1, K + 1)]
                    + ["limits"])


def write_csv(batch: Batch, out) -> None:
    """The CSV of ``batch`` (module docstring) written to the text stream ``out``."""
    K = batch.tau.shape[1]
    out.write(header(K) + "\n")
    for a, b in _blocks(batch):
        m = b - a
        comma = _text(m, ",")
        parts = [fixed(np.arange(a, b), 0)]
        cols = [(batch.tip[a:b, i], "tip") for i in range(3)] + [(batch.direction[a:b, i], "direction") for i in range(3)]
        cols += [(batch.tau[a:b, k], "tau") for k in range(K)] + [(batch.peak[a:b, k], "peak") for k in range(K)]
        for v, kind in cols:
            parts += [comma, fixed(v, _DECIMALS[kind])]
        flag = np.where(batch.within[a:b, None], _text(1, "ok\0\0\0\0\0"), _text(1, "OUTSIDE"))
        parts += [comma, flag, _text(m, "\n")]
        out.write(_join(parts))


def write_jsonl(batch: Batch, out) -> None:
    """One JSON object per set: {"set", "tip_mm", "tip_direction", "tau_N", "peak_strain", "within_limits"}."""
    for a, b in _blocks(batch):
        m = b - a
        parts = [_text(m, '{"set": '), fixed(np.arange(a, b), 0)]

        def vector(name, arr, kind):
            parts.append(_text(m, f', "{name}": ['))
            for i in range(arr.shape[1]):
                if i:
                    parts.append(_text(m, ", "))
                parts.append(fixed(arr[:, i], _DECIMALS[kind]))
            parts.append(_text(m, "]"))

        vector("tip_mm", batch.tip[a:b], "tip")
        vector("tip_direction", batch.direction[a:b], "direction")
        vector("tau_N", batch.tau[a:b], "tau")
        vector("peak_strain", batch.peak[a:b], "peak")
        parts.append(np.where(batch.within[a:b, None], _text(1, ', "within_limits": true}\n\0'),
                              _text(1, ', "within_limits": false}\n')))
        out.write(_join(parts))
