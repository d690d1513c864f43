"""The figure of measured tracking points against the model (``cppr-fab compare``), as PNG bytes.

One panel in the measurement's frame (x horizontal, z up, mm; the base frame unless the
measurement was given in the notch 1 frame, docs/frames.md): for each measured actuation the
model's centreline (line), its notch bases (hollow circles) and tip (hollow square), and the
measured points (crosses) in the same colour; the legend gives each q's RMS shape error
(Sec. IV-C) in mm and as a share of the robot length. Deterministic like the report figures
(:mod:`cppr_fab.report.figures`: bare Agg figure, fixed rcParams, no PNG software chunk).
"""

from __future__ import annotations

import numpy as np

from cppr_fab.model.design import Resolved
from cppr_fab.report import figures as plots

__all__ = ["MAX_DRAWN", "SIZE", "drawn", "figure_compare"]

SIZE = (8.0, 7.0)  # inches, at plots.DPI
#: Measured actuations drawn at most: more lines and legend entries cannot be told apart (and
#: matplotlib's legend placement grows with the square of the entries: 9 090 took minutes).
MAX_DRAWN = 12


def drawn(share) -> np.ndarray:
    """Indices (ascending) of the configurations drawn: all up to :data:`MAX_DRAWN`, else the largest
    RMS error and the others spread evenly over the file order."""
    m = len(share)
    if m <= MAX_DRAWN:
        return np.arange(m)
    pick = set(np.linspace(0, m - 1, MAX_DRAWN - 1).round().astype(int).tolist())
    pick.add(int(np.argmax(share)))
    extra = iter(i for i in range(m) if i not in pick)
    while len(pick) < MAX_DRAWN:
        pick.add(next(extra))
    return np.array(sorted(pick))


def figure_compare(resolved: Resolved, q, bases, tips, rms_mm, share, frame: str = "base") -> bytes:
    """PNG of measured points against the model.

    q (m,) mm; bases (m, n, 2) measured notch bases (x, z), mm, in ``frame``; tips (m, 2) measured
    tips, NaN where absent; rms_mm, share (m,) the RMS error in mm and divided by the robot length.
    """
    from cppr_fab.model.frames import origin_z

    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    share = np.asarray(share, dtype=float)
    show = drawn(share)
    total = share.size
    q, bases, tips = np.asarray(q, dtype=float)[show], np.asarray(bases)[show], np.asarray(tips)[show]
    rms_mm, share = np.asarray(rms_mm, dtype=float)[show], share[show]
    model = plots.actuated_shapes(resolved, q)  # eq 13's frame: origin at notch 1's base
    b = resolved.design.base_length
    up = np.array([0.0, b - origin_z(frame, b)])  # into the measurement's frame
    with matplotlib.rc_context(plots._RC):
        fig = Figure(figsize=SIZE, dpi=plots.DPI)
        FigureCanvasAgg(fig)
        ax = fig.add_subplot(1, 1, 1)
        cols = matplotlib.colormaps["viridis"](np.linspace(0.0, 0.9, len(q)))
        for k, qk in enumerate(q):
            c = cols[k]
            line = model.lines[k] + up
            ax.plot(line[:, 0], line[:, 1], color=c, lw=1.2,
                    label=f"q = {qk:.3g} mm: RMS {rms_mm[k]:.3g} mm = {100 * share[k]:.3g} % of L")
            ax.plot(model.bases[k, :, 0], model.bases[k, :, 1] + up[1], "o", ms=4, mfc="none", color=c)
            ax.plot(*(model.tips[k] + up), marker="s", ms=5, mfc="none", color=c)
            ax.plot(bases[k][:, 0], bases[k][:, 1], "x", ms=5, color=c)
            if np.all(np.isfinite(tips[k])):
                ax.plot(*tips[k], marker="x", ms=7, mew=1.5, color=c)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel(f"z (mm, {frame} frame)")
        ax.set_title(f"{resolved.design.name}: measured (crosses) against the model (lines; circles: notch "
                     "bases, squares: tip)\nRMS shape error over the notch bases, paper Sec. IV-C"
                     + (f"\n{q.size} of {total} measured actuations drawn (the largest error and an even "
                        "spread; compare.json has all)" if total > q.size else ""))
        ax.legend(loc="best", fontsize=6.5)
        return plots._png(fig)
