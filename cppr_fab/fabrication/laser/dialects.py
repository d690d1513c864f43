"""G-code dialects of rotary laser controllers: which words turn the beam and the assist gas on
and off, and how the power word is scaled.

A design picks a preset with ``fabrication.laser.controller`` and may override any of its keys
(``laser_on_code``, ``laser_off_code``, ``power_word``, ``power_scale``, ``gas_on_code``,
``gas_off_code``). Presets:

``linuxcnc``
    LinuxCNC and other RS-274/NGC interpreters (the NIST RS274NGC dialect). The laser runs as the
    spindle: ``M3 S<power>`` on, ``M5`` off, S in percent (set the spindle's PWM scale so that
    S100 is full power); assist gas on the flood-coolant output, ``M8`` on, ``M9`` off. Accepts
    G93 inverse-time feed and a rotary A axis in degrees.
``grbl``
    GRBL 1.1 in laser mode (``$32=1``) and grblHAL: ``M4 S<power>`` is dynamic power (GRBL
    scales the power with the actual speed, so corners and accelerations do not over-burn),
    ``M5`` off, S from 0 to 1000 (the default ``$30=1000``); assist air on the flood-coolant
    pin, ``M8`` on, ``M9`` off. Laser mode fires the beam only in G1/G2/G3 and, under M4, only
    while moving, so the pierce enters G1 without moving and dwells under M3 (constant power)
    before the cut's M4 (:data:`LASER_MODE_CONTROLLERS`). GRBL 1.1 accepts G93; stock GRBL drives X, Y and Z only, so a
    rotary attachment wired in place of the Y motor needs ``rotary_axis: Y`` (surface mm, the
    rotary's steps/mm set to the tube's circumference), while grblHAL also drives an A axis.

Both read parenthesised comments and ``G4 P<seconds>`` dwells. The power word is written as
``round(power_pct / 100 · full scale)`` with :data:`SCALES` giving the full scale of each kind.
"""

from __future__ import annotations

import re
from typing import Any

__all__ = ["DIALECT_KEYS", "LASER_MODE_CONTROLLERS", "PIERCE_CODE", "PRESETS", "SCALES", "dialect_problems",
           "power_value", "preset"]

#: Full-scale value of the power word for each ``power_scale``.
SCALES = {"percent": 100.0, "0-1000": 1000.0, "0-255": 255.0}

PRESETS: dict[str, dict[str, str]] = {
    "linuxcnc": {"laser_on_code": "M3", "laser_off_code": "M5", "power_word": "S", "power_scale": "percent",
                 "gas_on_code": "M8", "gas_off_code": "M9"},
    "grbl": {"laser_on_code": "M4", "laser_off_code": "M5", "power_word": "S", "power_scale": "0-1000",
             "gas_on_code": "M8", "gas_off_code": "M9"},
}

#: Controllers whose laser mode fires the beam only in a G1/G2/G3 motion mode, and under M4 only
#: while moving (GRBL 1.1 ``$32=1``, grblHAL: GRBL's doc/markdown/laser_mode.md). Their pierce
#: enters G1 without moving and dwells under :data:`PIERCE_CODE`, constant power.
LASER_MODE_CONTROLLERS = frozenset({"grbl"})
#: The constant-power code a laser-mode controller pierces with (M3 keeps the power while standing).
PIERCE_CODE = "M3"

#: The settings a preset fills in (a design may give any of them to override its preset).
DIALECT_KEYS = ("laser_on_code", "laser_off_code", "power_word", "power_scale", "gas_on_code", "gas_off_code")

_M_CODE = re.compile(r"^M[0-9]{1,3}$")
#: Letters the program already uses for something else: axes, feed, dwell, codes, line numbers.
_RESERVED = set("ABCFGMNOPXYZ")


def preset(controller: str) -> dict[str, str]:
    """The dialect settings of a preset (an unknown name gives {}: :func:`dialect_problems` reports it)."""
    return dict(PRESETS.get(controller, {}))


def power_value(power_pct: float, scale: str) -> float:
    """The power word's value for ``power_pct`` (0–100 %) on the given scale: the percentage itself,
    or rounded to the integer step of a 0–1000 or 0–255 controller (which take integers; a step is
    0.1 % or 0.4 % of full power)."""
    if scale == "percent":
        return float(power_pct)
    return float(round(power_pct / 100.0 * SCALES[scale]))


def dialect_problems(settings: dict[str, Any], field: str = "fabrication.laser.") -> list[tuple[str, str, Any]]:
    """(field, message, value) for every dialect setting that cannot be written (empty when all are)."""
    out: list[tuple[str, str, Any]] = []
    if settings.get("controller") not in PRESETS:
        out.append((field + "controller", "must be one of " + ", ".join(PRESETS), settings.get("controller")))
    for key in ("laser_on_code", "laser_off_code"):
        if key not in settings:  # an unknown preset fills nothing: that is reported once, above
            continue
        v = settings[key]
        if not (isinstance(v, str) and _M_CODE.match(v)):
            out.append((field + key, "must be an M-code such as M3 (M followed by 1-3 digits)", v))
    for key in ("gas_on_code", "gas_off_code"):
        if key not in settings:
            continue
        v = settings[key]
        if not (isinstance(v, str) and (v == "" or _M_CODE.match(v))):
            out.append((field + key, "must be an M-code such as M8, or \"\" for no assist-gas code", v))
    if not set(DIALECT_KEYS) <= set(settings):
        return out
    if (settings["gas_on_code"] == "") != (settings["gas_off_code"] == ""):
        out.append((field + "gas_off_code", "assist gas needs both an on and an off code, or neither",
                    settings.get("gas_off_code")))
    if settings.get("laser_on_code") == settings.get("laser_off_code"):
        out.append((field + "laser_off_code", "must differ from laser_on_code", settings.get("laser_off_code")))
    v = settings.get("power_word")
    if not (isinstance(v, str) and len(v) == 1 and v.isupper() and v not in _RESERVED):
        out.append((field + "power_word", "must be one capital letter not used for axes, feed, dwell or codes "
                    "(not " + ", ".join(sorted(_RESERVED)) + ")", v))
    if settings.get("power_scale") not in SCALES:
        out.append((field + "power_scale", "must be one of " + ", ".join(SCALES), settings.get("power_scale")))
    return out
