"""Calibration (model/calibration.py) on synthetic robots with known as-built terms.

A synthetic robot: a template with δ_eff = 0.3 mm (or 0.8 of that template's radial clearance
when smaller), μ = 0.1 and Δg = 0.02 mm on both tubes, simulated moving out and back at 10 q,
every notch base given 0.05 mm of seeded Gaussian noise per coordinate, then calibrated.

About the intervals: a 95 % interval misses its value in 1 of 20 fits by definition, so asserting
"inside the 95 % interval" for 3 terms on 8 robots at one seed would fail for about two seeds in
three however good the fit is. So the recovery test per robot asserts the 99.9 % interval (it
fails by chance once in a thousand per term), and the 95 % interval itself is tested for what it
claims — its coverage over 16 noise seeds.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.stats import t as student_t

from cppr_fab.app.design_file import load_design
from cppr_fab.model import as_built as ab
from cppr_fab.model import calibration as cal
from cppr_fab.model.design import resolve
from helpers import ROBOT_TEMPLATES, ROOT, TEMPLATES

NOISE = 0.05  # mm per coordinate, the tracking noise
NAMES = ("clearance", "friction", "depth_offset")


def _truth(design):
    return ab.AsBuilt(clearance=min(0.3, 0.8 * ab.radial_clearance(design)), friction=0.1,
                      depth_offset_outer=0.02, depth_offset_inner=0.02)


def _values(t: ab.AsBuilt):
    return np.array([t.clearance, t.friction, t.depth_offset_outer])


def _synthetic(design, q_design, terms, seed, noise=NOISE, base=None):
    q = np.linspace(-0.8 * q_design, 0.8 * q_design, 10)
    qq, s = np.r_[q, q], np.r_[np.full(10, ab.OUT), np.full(10, ab.BACK)]
    b = cal.model_bases(design, terms, qq, s, base)
    b = b + np.random.default_rng(seed).normal(0.0, noise, b.shape)
    return cal.Data(q=qq, direction=s, bases=b)


def _robots():
    """(id, design path, segment or None): every single-segment template and the two-segment
    robot's segments (with the other segment's transmission stiffness, held straight)."""
    out = [(p.stem, p, None) for p in TEMPLATES]
    out += [(f"{p.stem}-seg{k + 1}", p, k) for p in ROBOT_TEMPLATES for k in range(2)]
    return out


def _load(path, segment):
    if segment is None:
        r = resolve(load_design(path))
        return r.design, r.q, None
    from cppr_fab.app.robot_file import load_robot
    from cppr_fab.model.robot import resolve_robot

    rr = resolve_robot(load_robot(path))
    seg = rr.segments[segment]
    return seg.design, seg.resolved.q, cal.held_pairs(rr, segment)  # as calibrate --segment fits it


@pytest.mark.parametrize("rid,path,segment", _robots(), ids=[r[0] for r in _robots()])
def test_known_terms_are_recovered_within_their_intervals(rid, path, segment):
    d, q, base = _load(path, segment)
    truth = _truth(d)
    f = cal.fit(d, _synthetic(d, q, truth, seed=1, base=base), NAMES, base=base)
    half = f.stderr * student_t.ppf(0.9995, f.dof)  # the 99.9 % interval (module docstring)
    assert np.all(np.abs(f.values - _values(truth)) <= half), (f.values, _values(truth), f.ci95)
    assert f.rms_after.mean() < f.rms_before.mean()
    # the residual is the noise: its RMS per coordinate within 10 % of 0.05 mm (400 residuals)
    assert f.residual_rms_mm == pytest.approx(NOISE, rel=0.1)


def test_the_95_percent_interval_covers_as_claimed():
    d, q, _ = _load(ROOT / "templates" / "design6_square_s_shape.json", None)
    truth = _truth(d)
    hits = []
    for seed in range(16):
        f = cal.fit(d, _synthetic(d, q, truth, seed), NAMES)
        hits.append(np.abs(f.values - _values(truth)) <= f.ci95)
    # 16 draws at 95 %: fewer than 13 hits has probability 0.7 % per term
    assert np.all(np.sum(hits, axis=0) >= 13), np.sum(hits, axis=0)


@pytest.mark.parametrize("name", ["table1_nitinol", "design2_circle_tip_first", "design5_hexagon_retroflexion"])
def test_no_as_built_error_gives_zeros(name):
    d, q, _ = _load(ROOT / "templates" / f"{name}.json", None)
    exact = cal.fit(d, _synthetic(d, q, ab.AsBuilt(), 0, noise=0.0), NAMES)
    assert np.all(np.abs(exact.values) <= 1e-8)  # the data are the model: only the solver's round-off
    noisy = cal.fit(d, _synthetic(d, q, ab.AsBuilt(), 3), NAMES)
    half = noisy.stderr * student_t.ppf(0.9995, noisy.dof)
    assert np.all(np.abs(noisy.values) <= half)
    assert noisy.values[0] >= 0 and noisy.values[1] >= 0  # clearance and friction stay physical


@pytest.mark.parametrize("name", ["table1_nitinol", "design1_square_base_first", "design6_square_s_shape"])
def test_holdout_rms_falls_and_is_no_worse_than_in_sample_plus_noise(name):
    d, q, _ = _load(ROOT / "templates" / f"{name}.json", None)
    data = _synthetic(d, q, _truth(d), 2)
    h = cal.holdout(d, data, NAMES)
    f = cal.fit(d, data, NAMES)
    L = d.notches.segment_length() + d.tip_length
    assert h["rms_after"].mean() < h["rms_before"].mean()
    # noise alone puts sqrt(2)·σ of 2-D error on every notch base
    assert h["rms_after"].mean() <= f.rms_after.mean() + np.sqrt(2) * NOISE / L
    assert set(np.unique(data.q[h["test_index"]])).isdisjoint(h["train_q"])  # scored on unseen q only


def test_indistinguishable_terms_are_named():
    # equal flexural rigidity (eq 20) makes every notch's E_o I_o = E_i I_i: the ratio scales all
    # notches alike, so the shape at a given q barely sees it — the fit must say so
    d, q, _ = _load(ROOT / "templates" / "design2_circle_tip_first.json", None)
    f = cal.fit(d, _synthetic(d, q, _truth(d), 1), NAMES + ("modulus_ratio",))
    assert any("clearance and depth_offset" in w for w in f.warnings)
    k = list(f.names).index("clearance"), list(f.names).index("depth_offset")
    assert abs(f.corr[k]) > cal.CORRELATION_LIMIT


def test_too_few_residuals_and_unknown_names_are_refused():
    d, q, _ = _load(ROOT / "templates" / "table1_nitinol.json", None)
    data = _synthetic(d, q, ab.AsBuilt(), 0)
    with pytest.raises(ValueError, match="unknown parameter"):
        cal.fit(d, data, ("clearance", "stiction"))
    one = cal.Data(q=data.q[:1], direction=data.direction[:1], bases=data.bases[:1, :1])
    with pytest.raises(ValueError, match="cannot fit 3"):
        cal.fit(d, one, NAMES)


@pytest.mark.parametrize("name", ["table1_nitinol", "design6_square_s_shape"])
def test_a_released_first_notch_is_recovered(name):
    # ρ = 0.5: pushed, notch 1 takes half its free curvature; pushes are in the data (q < 0), so
    # the four terms are told apart (the depth offset may still trade against the clearance)
    d, q, _ = _load(ROOT / "templates" / f"{name}.json", None)
    truth = dataclasses.replace(_truth(d), first_notch_release=0.5)
    names = NAMES + ("first_notch_release",)
    f = cal.fit(d, _synthetic(d, q, truth, seed=1), names)
    want = np.r_[_values(truth), 0.5]
    half = f.stderr * student_t.ppf(0.9995, f.dof)  # the 99.9 % interval (module docstring)
    assert np.all(np.abs(f.values - want) <= half), (f.values, want, f.ci95)
    k = names.index("first_notch_release")
    assert f.ci95[k] < 0.05  # pinned down, not merely inside a wide interval
    assert not any("first_notch_release" in w for w in f.warnings)


def test_a_first_notch_release_without_pushes_is_named_unidentifiable():
    # only pulls: notch 1 is never pushed, the data do not depend on ρ at all and the fit says so
    d, q, _ = _load(ROOT / "templates" / "table1_nitinol.json", None)
    data = _synthetic(d, q, _truth(d), seed=1)
    pull = data.subset(data.q > 0)
    f = cal.fit(d, pull, ("clearance", "friction", "first_notch_release"))
    # its column of J is finite-difference round-off, not exactly zero: named by its interval
    assert any("do not determine first_notch_release" in w for w in f.warnings), f.warnings
    assert f.ci95[2] > 1.0  # wider than ρ's whole range [0, 1]
    assert not any("clearance" in w or "friction" in w for w in f.warnings)  # the pulls still fix those
