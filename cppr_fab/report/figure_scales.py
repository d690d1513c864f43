"""Scales and keys of the report figures: pure helpers that decide axis limits, 3-D box aspects,
label positions and colours (numpy; matplotlib only for its colour maps and the axes it is given).

:func:`strain_top` and :func:`spread_labels` scale and label the strain figure, :func:`notch_colours`
keys it by notch; :func:`section_limits` and :func:`box_aspect` keep the workspace and robot figures
to scale; :func:`q_norm` keys a colour by the actuation q (mm).
"""

from __future__ import annotations

import numpy as np

__all__ = ["box_aspect", "notch_colours", "q_norm", "scale_note", "section_limits", "spread_labels",
           "strain_top"]


def strain_top(data_max: float, limits) -> float:
    """Upper end of the strain figure's axis (a fraction): the data's peak and every limit
    (ε_FS, ε_max) within twice that peak, with 12 % headroom; a limit further up is named off the
    scale instead, so the curves keep the height of the plot."""
    ref = max([data_max] + [v for v in limits if v <= 2.0 * data_max])
    return 1.12 * ref if ref > 0 else 1.12 * max(limits)


def spread_labels(y: np.ndarray, gap: float, lo: float, hi: float) -> np.ndarray:
    """Label heights near ``y`` (any order) at least ``gap`` apart and inside [lo, hi] where the
    span allows: pushed up in order, then back down from the top (data units)."""
    order = np.argsort(y, kind="stable")
    v = np.clip(np.asarray(y, float)[order], lo, hi)
    for i in range(1, v.size):
        v[i] = max(v[i], v[i - 1] + gap)
    if v.size and v[-1] > hi:
        v[-1] = hi
        for i in range(v.size - 2, -1, -1):
            v[i] = min(v[i], v[i + 1] - gap)
    out = np.empty_like(v)
    out[order] = v
    return out


def notch_colours(n: int) -> np.ndarray:
    """RGBA (n, 4): one colour per notch, notch 1 (proximal) to n, from matplotlib's "turbo" map
    (its 5–95 % part: hues from blue to red that neighbouring notches can be told apart by)."""
    from matplotlib import colormaps

    return colormaps["turbo"](np.linspace(0.05, 0.95, n) if n > 1 else [0.05])


def q_norm(lo: float, hi: float):
    """The colour map and norm of the figures' q colours (coolwarm, 0 white-ish, each side
    saturating at its own range end) for a colour bar keyed by q (mm)."""
    from matplotlib import colormaps
    from matplotlib.colors import TwoSlopeNorm

    return colormaps["coolwarm"], TwoSlopeNorm(0.0, vmin=min(lo, -1e-12), vmax=max(hi, 1e-12))


def section_limits(points: np.ndarray, margin: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Axis limits (lo, hi) of the r–z section for its (N, 2) points (r ≥ 0, z), mm: r from 0, each
    axis the data's range grown by ``margin`` of the larger range on each side."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    pad = margin * float(max(hi - lo)) or 1.0
    return np.array([0.0, lo[1] - pad]), np.array([hi[0] + pad, hi[1] + pad])


def box_aspect(ax, points: np.ndarray, min_share: float = 0.0) -> np.ndarray:
    """Set a 3-D axes to its data's ranges, to scale (``set_box_aspect`` from the (N, 3) points'
    ranges, mm); an axis with less than ``min_share`` of the largest range is stretched up to that
    share. Returns each axis' stretch factor (1: to scale; inf: a flat axis given some depth)."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    span = hi - lo
    big = float(span.max()) or 1.0
    floor = max(min_share, 1e-3) * big  # a flat axis (a planar pose) keeps a sliver of depth
    shown = np.maximum(span, floor)
    mid = 0.5 * (lo + hi)
    for setter, c, w in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid, shown):
        setter(c - 0.5 * w, c + 0.5 * w)
    ax.set_box_aspect(tuple(shown / big))
    with np.errstate(divide="ignore"):
        return np.where(span > 0, shown / np.where(span > 0, span, 1.0), np.inf)


def scale_note(stretch: np.ndarray) -> str:
    """What :func:`box_aspect`'s factors mean for a title: "to scale", or the stretched axes
    ("z stretched 2.5×"; "y flat" for an axis the data does not span)."""
    parts = [f"{a} flat" if np.isinf(f) else f"{a} stretched {f:.2g}×" for a, f in zip("xyz", stretch) if f > 1.0]
    return ", ".join(parts) if parts else "to scale"
