"""The figure of ``cppr-fab calibrate``: measured notch bases against the model before and after
the calibration, as PNG bytes.

Two panels in the planar model frame (x horizontal, z up, mm), the model before (the design file's
model) and after (the fitted terms): per configuration the model's notch bases and tip joined by a
line (solid: moving outward, Pass 1; dashed: coming back, Pass 2) and the measured notch bases
(crosses) in the same colour (by q). Deterministic like the report figures
(:mod:`cppr_fab.report.figures`).
"""

from __future__ import annotations

import numpy as np

from cppr_fab.report import figures as plots

__all__ = ["figure_calibration", "figure_band", "report_block", "USES"]

#: what each output of build/check takes from a calibration block (docs/as-built.md)
USES = ("strain, buckling, closure, validity, the actuation range's ends, the figures' shapes, tracking.csv and "
        "the workspace: the robot as built, moving out (strain: the larger of out and back with friction); "
        "fit (C1xx), fabrication (C6xx), loads and stiffness, the notch table, design point, meshes and cut "
        "files: the design as cut")

SIZE = (12.0, 6.5)  # inches, at plots.DPI


def figure_calibration(name: str, q, direction, measured, before, after, rms_before, rms_after) -> bytes:
    """PNG of the two panels.

    q, direction (m,): mm and ±1; measured (m, n, 2) notch bases, mm; before, after (m, n + 1, 2)
    modelled notch bases and tip, mm; rms_before, rms_after (m,) the paper's RMS shape error as a
    share of L.
    """
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    q = np.asarray(q, float)
    order = np.argsort(np.unique(q, return_inverse=True)[1], kind="stable")
    levels = np.unique(q)
    cols = matplotlib.colormaps["viridis"](np.linspace(0.0, 0.9, max(len(levels), 1)))
    with matplotlib.rc_context(plots._RC):
        fig = Figure(figsize=SIZE, dpi=plots.DPI)
        FigureCanvasAgg(fig)
        for panel, (title, model, rms) in enumerate((("before: the design file's model", before, rms_before),
                                                     ("after: calibrated", after, rms_after))):
            ax = fig.add_subplot(1, 2, panel + 1)
            for k in order:
                c = cols[int(np.searchsorted(levels, q[k]))]
                style = "-" if direction[k] > 0 else "--"
                ax.plot(model[k, :, 0], model[k, :, 1], style, color=c, lw=1.0, marker="o", ms=2.5, mfc="none")
                ax.plot(measured[k, :, 0], measured[k, :, 1], "x", ms=4, color=c)
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_xlabel("x (mm)")
            ax.set_ylabel("z (mm)")
            ax.set_title(f"{title}\nmean RMS shape error {100 * float(np.mean(rms)):.3g} % of L "
                         f"(max {100 * float(np.max(rms)):.3g} %)", fontsize=9)
        fig.suptitle(f"{name}: measured notch bases (crosses) against the model (solid: outward, Pass 1; "
                     "dashed: back, Pass 2; colour: q)", fontsize=9)
        return plots._png(fig)


def report_block(design) -> dict:
    """report.json's ``calibration``: the design file's block, its terms in words, what uses it."""
    from cppr_fab.model import as_built as ab

    block = dict(design.extras["calibration"])
    return {"block": block, "terms": ab.describe(ab.terms(design)), "uses": USES}


def figure_band(name: str, out, back, friction: float) -> bytes:
    """PNG of the hysteresis band: at each q the notch bases and tip moving out (solid, Pass 1) and
    coming back (dashed, Pass 2), the area between them shaded (``out``, ``back``:
    :class:`cppr_fab.model.tracking.Tracking` at the same q, mm, in their frame)."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    levels = np.asarray(out.q, float)
    cols = matplotlib.colormaps["viridis"](np.linspace(0.0, 0.9, max(levels.size, 1)))
    tip = np.hypot(out.x[:, -1] - back.x[:, -1], out.z[:, -1] - back.z[:, -1])
    with matplotlib.rc_context(plots._RC):
        fig = Figure(figsize=(7.0, 6.5), dpi=plots.DPI)
        FigureCanvasAgg(fig)
        ax = fig.add_subplot(1, 1, 1)
        for k in range(levels.size):
            c = cols[k]
            ax.fill(np.r_[out.x[k], back.x[k, ::-1]], np.r_[out.z[k], back.z[k, ::-1]], color=c, alpha=0.25, lw=0)
            ax.plot(out.x[k], out.z[k], "-", color=c, lw=1.0, marker="o", ms=2.5, mfc="none",
                    label=f"q = {levels[k]:.3g} mm: tip {tip[k]:.3g} mm apart")
            ax.plot(back.x[k], back.z[k], "--", color=c, lw=1.0)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel(f"z (mm, {out.frame} frame)")
        ax.legend(fontsize=7, loc="best")
        what = (f"friction μ = {friction:.3g}: solid moving out (Pass 1), dashed coming back (Pass 2)" if friction > 0
                else "no friction in the model: the shapes moving out and back coincide")
        ax.set_title(f"{name}: hysteresis band\n{what}", fontsize=9)
        return plots._png(fig)
