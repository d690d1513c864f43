"""The print section of report.md: how each tube lies, which notches bridge, the plate on the bed,
the filament each tube takes, and the picture of the parts.

Pure formatting of report.json's ``tubes`` (``print_pose``, ``volume_mm3``, ``filament``) and
``plate`` blocks; :func:`filament` computes the filament figures the build stores there.
"""

from __future__ import annotations

import math

__all__ = ["filament", "print_section"]


def filament(volume_mm3: float, density_g_cm3: float | None) -> dict:
    """Filament for a part of ``volume_mm3`` (the solid mesh volume: a 100 % infill estimate, mm³),
    in mm³, cm³ and, when the material's density (g/cm³) is known, grams."""
    if not (math.isfinite(volume_mm3) and volume_mm3 >= 0):
        raise ValueError(f"volume must be a finite non-negative mm³ value, got {volume_mm3}")
    out = {"volume_mm3": volume_mm3, "volume_cm3": volume_mm3 / 1000.0, "density_g_cm3": density_g_cm3,
           "mass_g": None if density_g_cm3 is None else volume_mm3 / 1000.0 * density_g_cm3}
    return out


#: a laser design's meshes: what they are for (the files say it too: STL header, 3MF Title/Description)
_VIEW_ONLY = ("`outer.stl`, `inner.stl`, `assembly.3mf` and `plate.3mf` are **for viewing, not printing**: this "
              "design is laser-cut from thin-walled tubes that no printer's nozzle can print (a slicer warns about "
              "the walls and finds empty layers). The parts are cut by `outer.nc` and `inner.nc` (flat patterns: "
              "`outer.dxf`, `inner.dxf`); see the laser job below.")


def _g(x, digits: int = 4) -> str:
    return "—" if x is None else f"{float(x):.{digits}g}"


def print_section(report: dict, picture: str | None = None) -> list[str]:
    """The "Printing" section (markdown lines) with the picture of the parts; a design that is not
    printed gets, under "Parts", the note that its meshes are for viewing only and the picture."""
    if report.get("method") != "print":
        return ["## Parts", "", _VIEW_ONLY, ""] + (_picture(picture) if picture else [])
    tubes = report.get("tubes") or {}
    plate = report.get("plate") or {}
    L = ["## Printing", ""]
    if plate:
        bed = " × ".join(_g(v) for v in plate.get("bed_mm", []))
        turn = f", turned {_g(plate.get('angle_deg'))}° about z" if plate.get("pose") == "diagonal" else ""
        fit = ("fits" if plate.get("fits") else "**does not fit**")
        L += [f"`plate.3mf`: both tubes lying in their print pose side by side, **{plate.get('pose')}**{turn}, on "
              f"the {bed} mm bed (x × y × z, `fabrication.printer.bed_mm`) — {fit}, with "
              f"{_g(plate.get('room_mm'))} mm to spare beyond the {_g(plate.get('margin_mm'))} mm edge margin. "
              "Open it in the slicer as it is (do not re-arrange); `outer.stl` and `inner.stl` hold one tube each.",
              ""]
    rows = []
    total_cm3, total_g, known = 0.0, 0.0, True
    for name in ("outer", "inner"):
        t = tubes.get(name) or {}
        pose = t.get("print_pose") or {}
        fil = t.get("filament") or {}
        bridges = pose.get("bridging_notches") or []
        total_cm3 += fil.get("volume_cm3") or 0.0
        if fil.get("mass_g") is None:
            known = False
        else:
            total_g += fil["mass_g"]
        rows.append((name, "yes" if pose.get("turned_over") else "no",
                     ", ".join(map(str, bridges)) if bridges else "none",
                     _g(fil.get("volume_mm3")), _g(fil.get("volume_cm3")),
                     _g(fil.get("mass_g")) if fil.get("mass_g") is not None else "density not known"))
    L += ["| tube | turned over | notches printing as bridges | filament mm³ | cm³ | g |", "|---|---|---|---|---|---|"]
    L += ["| " + " | ".join(r) + " |" for r in rows]
    L += ["", "Print pose: tube axis along the bed's x, the notch direction vertical, ridges on the sides; each tube "
          "turned over so most backbones rest on the bed. A bridging notch's backbone prints over its cut face (the "
          "face with the peak strain): check it for sag. Filament is the solid volume (100 % infill) times the "
          "material's density; the slicer's own estimate replaces it once perimeters and infill are set.", ""]
    L += [f"Together: {_g(total_cm3)} cm³" + (f", {_g(total_g)} g." if known else
          " (give `density_g_cm3` in a material block for grams)."), ""]
    return L + (_picture(picture) if picture else [])


def _picture(name: str) -> list[str]:
    return [f"![Parts]({name})", "",
            "The parts as they are made: outer tube (blue), inner tube (orange) and the assembly, seen from −y, a little "
            "from above and from the base; the notches show as gaps in the top and bottom edges.", ""]
