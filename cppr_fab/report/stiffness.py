"""fig_stiffness.png: the tip's deflection against a tip force along each axis of the tip frame at
q = 0, with the load at which the peak strain reaches ε_FS marked (report.json ``stiffness``;
:mod:`cppr_fab.checks.stiffness`). Drawn with the report's own rendering (DPI, PNG settings)."""

from __future__ import annotations

from cppr_fab.report.figures import _RC, _png, _sparser_ticks

FIGURE = "fig_stiffness.png"
_LABEL = {"strain_max": "ε_max", "buckling": "notch buckling", "closure": "closure", "stability": "pair buckling",
          "equilibrium": "equilibrium"}


def stiffness_png(summary: dict) -> bytes:
    """The figure of ``summary["deflection"]`` (mm against N, one panel per tip-frame axis), drawn
    with the report's style and tick density and a fixed layout (tight_layout alone took a third of
    its time)."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    curves = summary["deflection"]
    k0 = summary["at"][0]
    with matplotlib.rc_context(_RC):
        fig = Figure(figsize=(12.0, 3.6))
        FigureCanvasAgg(fig)
        fig.subplots_adjust(left=0.06, right=0.99, bottom=0.15, top=0.84, wspace=0.28)
        for i, (axis, c) in enumerate(curves["axes"].items()):
            ax = fig.add_subplot(1, 3, i + 1)
            ax.plot(c["load_N"], c["deflection_mm"], "o-", color="C0", ms=3, lw=1.5,
                    label="tip deflection along the load")
            f = c["strain_design_N"]
            if f is not None:
                ax.axvline(f, color="C3", ls="--", lw=1.2,
                           label=f"peak strain at ε_FS = {100 * curves['strain_design']:g} %: {f:.3g} N")
            else:
                ax.text(0.02, 0.95, "ε_FS not reached in this range", transform=ax.transAxes, va="top")
            lin = c["deflection_mm"][1] / c["load_N"][1] if len(c["load_N"]) > 1 and c["load_N"][1] > 0 else None
            ax.set_title(f"tip-frame {axis}" + (f": {1 / lin:.3g} N/mm at small load" if lin else ""))
            ax.set_xlabel("tip force along the axis, N")
            ax.set_ylabel("deflection along it, mm")
            ax.grid(True, lw=0.3)
            ax.legend(fontsize=7, loc="lower right")
        fig.suptitle(f"Tip stiffness at q = {curves['q_mm']:g} mm (base frame; principal stiffnesses "
                     + ", ".join(f"{v:.3g}" for v in k0["principal_stiffness_N_mm"]) + " N/mm)")
        _sparser_ticks(fig)
        return _png(fig)


def stiffness_markdown(summary: dict, figure: str | None) -> list[str]:
    """report.md's stiffness section: the principal tip stiffnesses at q = 0 and at the design
    point, the load capacity along ±x, ±y, ±z of the tip frame to every limit there, and the figure."""
    L = ["## Stiffness", "", f"Tip stiffness of the unloaded pair ({summary['elements_per_notch']} elements per notch; "
         f"{summary['frame']}). Principal stiffnesses are those of the translational compliance block, softest "
         "first, with their directions.", ""]
    L += ["| q (mm) | principal stiffness (N/mm) | directions |", "|---|---|---|"]
    for a in summary["at"]:
        ks = ", ".join(f"{v:.4g}" for v in a["principal_stiffness_N_mm"])
        dirs = "; ".join("[" + ", ".join(f"{c:.3f}" for c in v) + "]" for v in a["principal_directions"])
        L.append(f"| {a['q_mm']:.4g} | {ks} | {dirs} |")
    L.append("")
    L += [f"Load capacity: the tip force (N) along each axis of the tip frame at which each limit is first "
          f"reached ({summary['elements_per_notch']} elements per notch; each crossing to a relative "
          f"{summary.get('capacity_rtol', 1e-7):g}; `cppr-fab stiffness DESIGN --q Q` prints the same). "
          "ε_FS is the warning limit; the governing limit is the first failure; — not reached before it "
          "(or beyond 10⁴ N). Notch buckling: a compressed notch at Euler's π²E·I_min/h²; pair buckling: the "
          "pair's equilibrium stops being stable in plane (the last stable load).", ""]
    names = ("strain_design", "strain_max", "buckling", "closure", "stability", "equilibrium")
    L += ["| q (mm) | direction | ε_FS (warn) | ε_max | notch buckling | closure | pair buckling | equilibrium "
          "| governs |",
          "|---|---|---|---|---|---|---|---|---|"]
    for a in summary["at"]:
        for c in a.get("capacity", ()):
            cells = ["—" if c["limits_N"][k] is None else f"{c['limits_N'][k]:.4g}" for k in names]
            gov = _LABEL.get(c["governing"], "—")
            L.append(f"| {a['q_mm']:.4g} | {c['direction']} | " + " | ".join(cells) + f" | {gov} |")
    L.append("")
    if figure:
        L += [f"![tip deflection against load]({figure})", ""]
    return L
