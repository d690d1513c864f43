"""The FEA check in reports: the Fig. 5-style figure of the study and the design report's FEA section."""

from __future__ import annotations

import io

__all__ = ["fig5_png", "fea_section", "fea_markdown", "fea_tip_lines", "fea_meaning_lines", "notch_list"]


def fig5_png(rows: list[dict]) -> bytes:
    """PNG bytes: γ*_model (one line: it depends on g* only) and γ*_FEA per configuration vs g*."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0, 4.2), dpi=120)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    cfgs = list(dict.fromkeys((r["h_star"], r["c_star"]) for r in rows))
    model = sorted({(r["g_star"], r["gamma_star_model"]) for r in rows})
    ax.plot([g for g, _ in model], [m for _, m in model], "k-", lw=2, label="model (any h*, c*)")
    for h, c in cfgs:
        pts = sorted((r["g_star"], r["gamma_star_fea"]) for r in rows if (r["h_star"], r["c_star"]) == (h, c))
        ax.plot([g for g, _ in pts], [v for _, v in pts], "o--", ms=4, label=f"FEA h*={h:g}, c*={c:g}")
    ax.set_xlabel("g* = g / OD")
    ax.set_ylabel("γ* = γ / OD")
    ax.set_title("Neutral-axis offset, OD 3 mm / wall 0.1 mm (paper Fig. 5)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    return buf.getvalue()


def fea_markdown(name: str, res: dict, checks) -> str:
    """``cppr-fab fea -o``'s document: the FEA section of a design's report under its own title."""
    body = fea_section(res, checks)
    return "\n".join([f"# FEA check of the beam model: {name}", ""] + body[2:]) + "\n"


def _num(v, fmt: str) -> str:
    return "—" if v is None else format(v, fmt)


def fea_section(res: dict | None, checks) -> list[str]:
    """Markdown lines of the FEA check: per notch γ_FEA against γ̄ and (EI)_FEA against E·I for both
    tubes, the mesh convergence, the tip at q_design with the FEA values substituted, and C508.
    Nothing when the design was not checked by FEA."""
    if not res:
        return []
    L = ["## FEA check of the beam model", "",
         "Each checked notch's periodic cell (c/2, notch, c/2) of each tube in pure bending, P2 tetrahedra "
         "(paper Sec. II-G). γ_FEA from the end faces (zero axial force), γ_mid where ε_zz crosses zero at "
         "mid-notch; (EI)_FEA = moment per radian × h (rigid c/2, as the model assumes); Δ fine = relative "
         "difference to the finer mesh." + (f" The cells are the part {res['geometry']}." if res.get("geometry") else ""),
         "", "| notch | tube | γ̄ mm | γ_FEA mm | γ_FEA/γ̄ | γ_mid mm | E·I N·mm² | (EI)_FEA N·mm² | (EI)_FEA/EI "
         "| ε_edge FEA/model | Δγ fine | ΔEI fine |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in res["notches"]:
        for t in ("outer", "inner"):
            d, rd = r[t]["default"], r[t]["relative_difference"]
            e = max(d["strain_backbone"], d["strain_cut"]) / max(d["strain_backbone_model"], d["strain_cut_model"])
            L.append(f"| {r['notch']} | {t} | {d['gamma_model']:.4f} | {d['gamma_ends']:.4f} "
                     f"| {_num(r[t]['gamma_ratio'], '.4f')} | {d['gamma_mid']:.4f} | {d['EI_model']:.5g} "
                     f"| {d['EI']:.5g} | {r[t]['EI_ratio']:.4f} | {e:.3f} | {_num(rd['gamma_ends'], '.2e')} "
                     f"| {_num(rd['EI'], '.2e')} |")
    L += [""] + [f"- {ln}" for ln in fea_tip_lines(res)] + [""]
    L += [f"- `{c.code}` notch {c.notch}: **{c.status}** — {c.message}" for c in checks] + [""]
    meaning = fea_meaning_lines(res)
    if meaning:
        L += ["### What the stiffness gap means for this design", ""] + [f"- {ln}" for ln in meaning] + [""]
    return L


def notch_list(notches) -> str:
    """``notch 10``, ``notches 1–9``, ``notches 1, 3, 5–9`` (1-based, sorted, runs joined)."""
    ks = sorted(notches)
    runs, start = [], None
    for i, k in enumerate(ks):
        start = k if start is None else start
        if i + 1 == len(ks) or ks[i + 1] != k + 1:
            runs.append(f"{start}" if start == k else (f"{start}, {k}" if k == start + 1 else f"{start}–{k}"))
            start = None
    return ("notch " if len(ks) == 1 else "notches ") + ", ".join(runs)


def _at(t: dict) -> str:
    return f"x = {t['x_mm']:.3f}, z = {t['z_mm']:.3f} mm, θ = {t['theta_rad']:.4f} rad"


def fea_tip_lines(res: dict) -> list[str]:
    """The tip at q_design by the model and with the FEA values: in the solved notches alone, and
    in every notch (the others at the ratios the solved ones give, interpolated over the cut size)."""
    solved = res.get("tip_fea_notches") or [r["notch"] for r in res["notches"]]
    every = res.get("every_notch")
    n = len(every["notches"]) if every else None
    others = [] if n is None else [j for j in range(1, n + 1) if j not in solved]
    L = [f"Tip at q_design = {res['q_mm']:.4f} mm by the beam model: {_at(res['tip_model'])}."]
    where = (f"{notch_list(solved)} alone (the beam model's in {notch_list(others)})" if others else
             f"{notch_list(solved)} (every notch solved)" if n is not None else f"the checked {notch_list(solved)}")
    L.append(f"With γ_FEA and (EI)_FEA in {where}: {_at(res['tip_fea'])}; the tip moves {res['tip_shift_mm']:.3f} mm.")
    if every:
        how = ("every notch solved: the same values" if not others else
               f"{notch_list(others)} at the γ_FEA/γ̄ and (EI)_FEA/EI of {notch_list(solved)}"
               + (", the same for all" if len(solved) == 1 else
                  ", interpolated linearly over the cut size g, the nearest solved value beyond them"))
        L.append(f"With FEA values in every notch ({how}): {_at(every['tip'])}; the tip moves "
                 f"{every['tip_shift_mm']:.3f} mm.")
        if others:
            L.append("The first figure leaves the unsolved notches at the beam model's stiffness, which no FEA "
                     "supports; the second is the estimate. Solving more notches (--notches LIST, --all) narrows "
                     "it; the shallowest and the deepest cut bracket the interpolation.")
    return L


def fea_meaning_lines(res: dict) -> list[str]:
    """What (EI)_FEA/EI below 1 means for the design (tension and force, whether the shape at a
    given q changes) and where the beam model's stiffness comes from. Empty without ``every_notch``."""
    e = res.get("every_notch")
    if not e:
        return []
    rows = res["notches"]
    per_tube = {t: [r[t]["EI_ratio"] for r in rows] for t in ("outer", "inner")}
    if len(rows) == 1:
        said = (f"(EI)_FEA/EI = {per_tube['outer'][0]:.3f} (outer), {per_tube['inner'][0]:.3f} (inner) at "
                f"{notch_list([rows[0]['notch']])}")
    else:
        said = (f"(EI)_FEA/EI = {min(per_tube['outer']):.3f}–{max(per_tube['outer']):.3f} (outer), "
                f"{min(per_tube['inner']):.3f}–{max(per_tube['inner']):.3f} (inner) over the solved "
                f"{notch_list([r['notch'] for r in rows])}")
    lo = min(min(v) for v in per_tube.values())
    hi = max(max(v) for v in per_tube.values())
    soft = f"{100 * (1 - hi):.0f} %" if abs(hi - lo) < 0.005 else f"{100 * (1 - hi):.0f}–{100 * (1 - lo):.0f} %"
    L = [f"{said}: the cells are {soft} softer than the beam model's E·I over the notch length h."]
    diff = 100 * e["tube_ratio_difference_max"]
    if e["tubes_alike"]:
        L.append(f"Both tubes' ratios agree within {diff:.2g} % in every notch (within the FEA's 1 % convergence "
                 "criterion): in each notch both tubes' stiffness scales alike, which changes the force at a given q "
                 "and not the shape (eq 7: τ·d balances both tubes' E·I·κ; eq 8 holds no stiffness). The shape moves "
                 f"only as far as the ratio changes from notch to notch ({e['tip_shift_EI_only_mm']:.3f} mm at the tip "
                 f"with (EI)_FEA alone, every notch) and γ_FEA differs from γ̄ ({e['tip_shift_gamma_only_mm']:.3f} mm "
                 f"with γ_FEA alone): {e['tip_shift_mm']:.3f} mm together.")
    else:
        L.append(f"The tubes' ratios differ by up to {diff:.2g} % in a notch (more than the FEA's 1 % convergence "
                 "criterion): the stiffness does not scale alike, so the shape at a given q changes too — "
                 f"{e['tip_shift_EI_only_mm']:.3f} mm at the tip with (EI)_FEA alone, "
                 f"{e['tip_shift_gamma_only_mm']:.3f} mm with γ_FEA alone, {e['tip_shift_mm']:.3f} mm together.")
    t0, t1 = e["tau_model_N"], e["tau_N"]
    if t0:
        k = t1 / t0
        L.append(f"Tension and force scale with the stiffness: at q_design the beam model needs τ = {t0:.4g} N, the "
                 f"FEA values {t1:.4g} N ({100 * (k - 1):+.0f} %): expect that much less actuator force at the design "
                 f"point than the beam model says, and a given force bends the pair further (about "
                 f"{1 / k:.3g}×); the curvature and strain at a given q follow the shape, not the force.")
    mid = [abs(r[t]["default"]["gamma_mid"] / r[t]["default"]["gamma_model"] - 1)
           for r in rows for t in ("outer", "inner") if r[t]["default"]["gamma_model"] > 0]
    L.append("Where the beam model's stiffness comes from: E times the second moment of area of each notch's cut "
             "cross-section about its own neutral axis (cppr_fab/model/sections.py; eqs 1–3), acting over the notch "
             "length h, with the parts of length c between notches taken as rigid (paper Sec. II). The FEA cell "
             "(c/2, notch, c/2) has what that leaves out: the c parts are not rigid, they bend too, most next to the "
             "notch ends where the section changes; (EI)_FEA = moment per radian × h puts the whole cell's "
             "compliance into h."
             + (f" The cut section itself behaves as the model says: the strain at mid-notch crosses zero within "
                f"{100 * max(mid):.2g} % of γ̄ (γ_mid)." if mid else "")
             + " Longer notches against c narrow the gap (docs/fea-study.md: (EI)_FEA/EI 0.88–0.89 at h/c = 7, "
               "0.17–0.44 at h/c = 1/7); checks C501 and C505 warn where c is long.")
    return L
