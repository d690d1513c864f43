"""The paper's Fig. 5 study: model and FEA neutral-axis offsets γ* over g* for five h*/c* (Sec. II-G).

OD 3 mm, wall 0.1 mm, flat cuts; (h*, c*) = (1.75, 0.25), (1.5, 0.5), (1, 1), (0.5, 1.5),
(0.25, 1.75); g* from 0.3 to 0.9. Starred quantities are divided by OD. The model's γ* depends
on g* alone (a flat line per g*); the FEA's falls below it where the rigid parts bend. The paper's
findings, which :func:`trends_hold` tests: for every g* the gap |γ*_model − γ*_FEA| shrinks from
0.25/1.75 to 1.75/0.25, and for every configuration it shrinks as g* grows.
"""

from __future__ import annotations

import functools

import numpy as np

from cppr_fab.fea.analysis import analyse_cell
from cppr_fab.fea.cell import NotchCell
from cppr_fab.model.values import TubeSection

__all__ = ["FIG5_CONFIGS", "FIG5_G", "FIG5_OD", "FIG5_WALL", "study_point", "fig5_study", "trends_hold",
           "CSV_FIELDS", "study_points"]

FIG5_OD, FIG5_WALL = 3.0, 0.1
FIG5_CONFIGS = ((1.75, 0.25), (1.5, 0.5), (1.0, 1.0), (0.5, 1.5), (0.25, 1.75))
FIG5_G = (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)
#: Any E: γ does not depend on it (linear elasticity); 1 GPa keeps the numbers readable.
_E = 1000.0
CSV_FIELDS = ("h_star", "c_star", "g_star", "gamma_star_model", "gamma_star_fea", "gamma_star_fea_fine",
              "gamma_star_mid", "gap", "EI_ratio", "gamma_relative_difference", "dofs", "dofs_fine")


def study_point(h_star: float, c_star: float, g_star: float, *, fine: bool = True) -> dict:
    """One Fig. 5 point: the cell of OD 3 / wall 0.1 at (h*, c*, g*), both refinements."""
    od = FIG5_OD
    cell = NotchCell(TubeSection("circle", od, FIG5_WALL), "flat", g_star * od, h_star * od, c_star * od, _E,
                     chord_mm=min(0.005, FIG5_WALL / 30))
    st = analyse_cell(cell, fine=fine)
    r, f = st.default, st.fine
    return {
        "h_star": h_star, "c_star": c_star, "g_star": g_star,
        "gamma_star_model": r.gamma_model / od,
        "gamma_star_fea": r.gamma_ends / od,
        "gamma_star_fea_fine": f.gamma_ends / od if f else float("nan"),
        "gamma_star_mid": r.gamma_mid / od,
        "gap": abs(r.gamma_model - r.gamma_ends) / od,
        "EI_ratio": r.EI / r.EI_model,
        "gamma_relative_difference": st.differences()["gamma_ends"],
        "dofs": r.dofs, "dofs_fine": f.dofs if f else 0,
    }


def _point(hcg: tuple[float, float, float], fine: bool) -> dict:
    return study_point(*hcg, fine=fine)


def study_points(configs=FIG5_CONFIGS, g_values=FIG5_G) -> list[tuple[float, float, float]]:
    """The study's (h*, c*, g*) in row order: configuration order, then g*."""
    return [(h, c, g) for h, c in configs for g in g_values]


def fig5_study(*, fine: bool = True, configs=FIG5_CONFIGS, g_values=FIG5_G, progress=None, mapper=None) -> list[dict]:
    """Every point of the study (rows in configuration order, then g*).

    ``mapper(fn, points) -> [fn(p) for p in points]`` solves the points, e.g. each as a task on a
    cluster (the same numbers wherever they are computed); without it they are solved here one by
    one, ``progress`` called before each."""
    if mapper is not None:
        return list(mapper(functools.partial(_point, fine=fine), study_points(configs, g_values)))
    rows = []
    for h, c in configs:
        for g in g_values:
            if progress:
                progress(f"h* {h:g} c* {c:g} g* {g:g}")
            rows.append(study_point(h, c, g, fine=fine))
    return rows


def trends_hold(rows: list[dict]) -> dict[str, bool]:
    """The paper's two stated trends over the rows of :func:`fig5_study`."""
    gap = {(r["h_star"], r["c_star"], r["g_star"]): r["gap"] for r in rows}
    cfgs = [c for c in FIG5_CONFIGS if any((c[0], c[1], g) in gap for g in FIG5_G)]
    gs = sorted({k[2] for k in gap})
    by_config = all(
        np.all(np.diff([gap[(h, c, g)] for h, c in cfgs]) > 0) for g in gs)  # 1.75/0.25 first
    by_depth = all(np.all(np.diff([gap[(h, c, g)] for g in gs]) < 0) for h, c in cfgs)
    return {"gap_shrinks_with_longer_notches": bool(by_config), "gap_shrinks_with_depth": bool(by_depth)}
