"""Small builders shared by the core tests (designs as dicts, the way users write them)."""

from __future__ import annotations

import copy
import json
import math
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: single-segment templates (every single-segment test runs on each); multi-segment robots apart;
#: design spaces (explore's SPACE.json, with "variables") are not designs
_DESIGNS = [p for p in sorted((ROOT / "templates").glob("*.json")) if "variables" not in json.loads(p.read_text())]
TEMPLATES = [p for p in _DESIGNS if "segments" not in json.loads(p.read_text())]
ROBOT_TEMPLATES = [p for p in _DESIGNS if "segments" in json.loads(p.read_text())]

#: The paper's Table I notch table, typed in independently of templates/table1_nitinol.json:
#: (h, g_outer, g_inner, phi_outer) in mm and rad, flat-cut depths; c = 3.27 mm.
TABLE1_ROWS = (
    (2.17, 3.63, 3.09, math.pi), (2.28, 3.70, 3.16, math.pi), (2.24, 3.68, 3.14, math.pi),
    (2.20, 3.65, 3.12, math.pi), (2.11, 3.55, 3.01, math.pi), (2.04, 3.32, 2.77, 0.0), (2.16, 3.62, 3.09, 0.0),
    (2.24, 3.68, 3.14, 0.0), (2.22, 3.66, 3.13, 0.0), (2.35, 3.72, 3.18, 0.0),
)
TABLE1_C = 3.27


def template(name: str) -> dict:
    return json.loads((ROOT / "templates" / f"{name}.json").read_text())


def uniform_design(n: int = 6, *, section: str = "circle", cut: str = "flat", h: float = 2.0, c: float = 3.0,
                   g_o: float = 3.5, g_i: float = 3.0, phi: str | int = "pi") -> dict:
    """A notch-table design with n identical notches (nitinol-sized tubes)."""
    od_o, od_i = (4.02, 3.5) if section == "circle" else (6.0, 4.6)
    wall = 0.16 if section == "circle" else 0.5
    return {
        "format": 1, "name": f"uniform_{section}_{cut}", "section": section,
        "material": "nitinol_superelastic",
        "outer_tube": {"od": od_o, "wall": wall}, "inner_tube": {"od": od_i, "wall": 0.15 if section == "circle" else 0.5},
        "strain_design": 0.02, "fabrication": {"method": "laser" if cut == "radial" else "print", "cut": cut},
        "notches": {"c": c, "rows": [{"h": h, "g_outer": g_o, "g_inner": g_i, "phi_outer": phi} for _ in range(n)]},
        "base_length": 5.0, "inner_extension": 10.0,
    }


def with_changes(data: dict, **changes) -> dict:
    out = copy.deepcopy(data)
    out.update(changes)
    return out


def with_load_blocks(data: dict, loads=None, requirements=None) -> dict:
    """A copy of a design or robot file with its ``loads`` / ``requirements`` blocks (None: as it was)."""
    blocks = {"loads": loads, "requirements": requirements}
    return with_changes(data, **{k: v for k, v in blocks.items() if v is not None})


def no_children_left() -> bool:
    """True when this process has no child (running or unreaped)."""
    import os

    try:
        os.waitpid(-1, os.WNOHANG)
    except ChildProcessError:
        return True
    return False


def output_entries(out: Path, name: str) -> list[str]:
    """What a finished build leaves in ``out`` for ``name``: the folder and the hidden ``.cppr-fab``,
    which holds nothing of that name but its lock and record (no staging folder, no earlier version)."""
    mine = sorted(p.name for p in (out / ".cppr-fab").iterdir() if p.name.startswith(f"{name}@"))
    assert mine == [f"{name}@lock", f"{name}@record"], mine
    assert (out / name).is_dir() and not (out / name).is_symlink()
    return sorted([name, ".cppr-fab"])


def _have_fea() -> bool:
    """Whether the ``fea`` extra (scikit-fem, cholespy) is installed; in CI it must be."""
    try:
        import cholespy  # noqa: F401
        import skfem  # noqa: F401
    except ImportError:  # pragma: no cover
        if os.environ.get("CI") == "true":
            raise
        return False
    return True


HAVE_FEA = _have_fea()
#: marks a test that needs the ``fea`` extra
needs_fea = pytest.mark.skipif(not HAVE_FEA, reason="the fea extra is not installed")


def printed_robot(shape: str) -> dict:
    """A printed two-segment robot of square or hexagonal ColorFabb HT tubes (flat cuts), as a
    user would write it: segment 2 (7.0 / 4.6 mm, wall 0.8) carries a 90°-step transmission
    (h 3 mm, gap 1 mm, at most 10 % of its stiffness, which cuts through the bore) through segment 1 (14 / 10.8 mm), which bends gently enough (20° square,
    25° hexagon over 120 mm) for that transmission to follow within the 4 % design strain."""
    return {
        "format": 1, "name": f"{shape}_two_segment_print", "description": "printed two-segment robot (tests)",
        "section": shape, "material": "colorfabb_ht", "strain_design": 0.04,
        "fabrication": {"method": "print", "printer": {"nozzle_mm": 0.4, "bed_mm": [250, 210, 210]}, "cut": "flat"},
        "actuation": {"z0_range": [0.0, 20.0]},
        "segments": [
            {"outer_tube": {"od": 14.0, "wall": 1.2}, "inner_tube": {"od": 10.8, "wall": 1.0},
             "target": {"curve": {"type": "arc", "length": 120.0, "tip_angle_deg": 20 if shape == "square" else 25},
                        "n": 8, "beta": 0.5},
             "base_length": 15.0, "tip_length": 2.0, "inner_extension": 20.0},
            {"outer_tube": {"od": 7.0, "wall": 0.8}, "inner_tube": {"od": 4.6, "wall": 0.8},
             "target": {"curve": {"type": "arc", "length": 50.0, "tip_angle_deg": 60}, "n": 6, "beta": 0.5},
             "base_length": 155.0, "tip_length": 1.0, "inner_extension": 20.0,
             "transmission": {"h": 3.0, "gap": 1.0, "step_deg": 90, "share_max": 0.1}},
        ],
    }


def catches(pid: int, sig: int) -> bool:
    """Whether process ``pid`` has a handler for ``sig`` now (False once it is gone)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("SigCgt:"):
                return bool(int(line.split()[1], 16) >> (sig - 1) & 1)
    except OSError:
        pass
    return False
