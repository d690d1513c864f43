"""Laser jobs for CPPR tubes: notch contours on the unwrapped surface, DXF flat patterns and
rotary G-code.

:mod:`.settings` (the laser block and its checks), :mod:`.contours` (bulge polylines, unwrapping)
and :mod:`.job` (notch cuts, beam paths, marks) are pure geometry; :mod:`.gcode` writes text;
:mod:`.dxf` needs ezdxf and is imported only when :func:`dxf_bytes` is called, so importing this
package stays light.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from cppr_fab.model.values import Design
from cppr_fab.fabrication.laser.settings import LaserSettings, laser_problems, laser_settings

if TYPE_CHECKING:
    from cppr_fab.fabrication.laser.gcode import gcode_text, job_gcode_text
    from cppr_fab.fabrication.laser.job import BeamPath, LaserJob, Mark, NotchCut, beam_path, laser_job, laser_sheet

#: the jobs and their G-code, imported on first use: ``check`` reads only the settings' problems
_LAZY = {"gcode_text": "gcode", "job_gcode_text": "gcode", **dict.fromkeys(
    ("BeamPath", "LaserJob", "Mark", "NotchCut", "beam_path", "laser_job", "laser_sheet"), "job")}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def dxf_bytes(design: Design, tube: str, *, r12: bool = False) -> bytes:
    """The flat-pattern DXF of one tube ("outer" | "inner"): R2010 (bulge fillets) by default, R12
    (plain POLYLINEs, fillets flattened) with ``r12=True``. See :mod:`cppr_fab.fabrication.laser.dxf`."""
    from cppr_fab.fabrication.laser.dxf import dxf_bytes as _dxf_bytes

    return _dxf_bytes(design, tube, r12=r12)


def job_dxf_bytes(job: LaserJob, *, r12: bool = False) -> bytes:
    """:func:`dxf_bytes` of a :class:`LaserJob` already made (:func:`laser_job`)."""
    from cppr_fab.fabrication.laser.dxf import job_dxf_bytes as _job_dxf_bytes

    return _job_dxf_bytes(job, r12=r12)


__all__ = [
    "BeamPath",
    "LaserJob",
    "LaserSettings",
    "Mark",
    "NotchCut",
    "beam_path",
    "dxf_bytes",
    "gcode_text",
    "job_dxf_bytes",
    "job_gcode_text",
    "laser_job",
    "laser_problems",
    "laser_settings",
    "laser_sheet",
]
