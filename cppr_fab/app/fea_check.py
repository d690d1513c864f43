"""What ``build --fea`` needs of the FEA check, below the command layer: the extra's presence,
the notch list and the check itself (report.json's ``fea`` and C508). The ``fea`` command
(:mod:`cppr_fab.app.fea_cli`) and the build both use it; neither imports the other's module.
"""

from __future__ import annotations

#: What to install for the FEA (the ``fea`` extra).
NEEDS_EXTRA = "pip install -e '.[fea]' (scikit-fem, cholespy)"


def missing_extra(what: str) -> str | None:
    """None when the ``fea`` extra imports; else the message saying exactly what to install."""
    try:
        import cholespy  # noqa: F401
        import skfem  # noqa: F401
    except ImportError:
        return f"{what} needs the optional extra: {NEEDS_EXTRA}"
    return None


def notch_indices(spec: str | None, n: int, benchmark: int) -> list[int]:
    """0-based notches, in order, from a 1-based list ``"1,4,7"`` or ``"all"``; None: the benchmark notch.

    Raises ValueError naming the allowed range for anything else: an empty list or item, a
    number that is not a plain decimal integer, one outside 1..n, one listed twice."""
    if spec is None:
        return [benchmark]
    if spec.strip() == "all":
        return list(range(n))
    allowed = f"1..{n} or 'all'"
    items = [t.strip() for t in spec.split(",")]
    if not all(t.isascii() and t.isdigit() for t in items):  # int() would take "1_0", "٣" or "+2"
        raise ValueError(f"comma-separated notch numbers {allowed}, got {spec!r}")
    numbers = [int(t) for t in items]
    if not all(1 <= k <= n for k in numbers):
        raise ValueError(f"notch numbers must be in {allowed}, got {spec!r}")
    twice = sorted({k for k in numbers if numbers.count(k) > 1})
    if twice:
        raise ValueError(f"notch {twice[0]} is listed twice; give each of {allowed} once, got {spec!r}")
    return sorted(k - 1 for k in numbers)


def build_notches(resolved, spec: str) -> list[int]:
    """The 0-based notches ``build --fea`` solves: ``spec`` is "benchmark", "all" or a 1-based
    list. Raises OptionError naming ``--fea-notches``; called as soon as the design is resolved
    (the notch count is known only then), before any mesh is built or file written."""
    from cppr_fab.model.errors import OptionError, Problem

    try:
        return notch_indices(None if spec == "benchmark" else spec, resolved.design.notches.n, resolved.benchmark)
    except ValueError as e:
        raise OptionError(Problem("--fea-notches", str(e))) from None


def design_check(resolved, idx: list[int], progress, *, fine: bool = True) -> tuple[dict, list]:
    """The FEA check of a resolved design for ``build --fea``: (report.json's ``fea``, C508 results).

    ``idx``: 0-based notches (:func:`build_notches`). Raises DesignError for a cell the swept mesh
    cannot describe (before anything is written)."""
    from cppr_fab.checks.validity import fea_neutral_axis
    from cppr_fab.fea.design_check import check_design
    from cppr_fab.model.errors import DesignError, Problem

    try:
        res = check_design(resolved.design, resolved.q, idx, fine=fine, progress=progress)
    except ValueError as e:  # a cell the swept mesh cannot describe (a flat cut past the bore)
        raise DesignError(Problem("--fea", str(e))) from None
    return res, fea_neutral_axis(res["notches"])
