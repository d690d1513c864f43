"""The GRBL preset's programs as GRBL 1.1 runs them in laser mode ($32=1).

The interpreter below follows GRBL's doc/markdown/laser_mode.md, written for these tests from
that document (not from cppr-fab's writer): the motion mode is G0 at power-up and modal; the beam
can fire only in a G1, G2 or G3 motion mode (G0 always runs it dark, and only updates the modal
state); M3 is constant power, on whenever the motion mode allows it, moving or not; M4 is dynamic
power, on only while the machine moves; M5 and S0 turn it off. pygcode reads the words.

Each block is reduced to what the beam does: a motion with the beam on or off, and a dwell with the
beam on or off. The program must pierce every notch with the beam actually on (M3 in G1 modal
during its G4), never stand with the beam on outside a pierce, cut every contour with the beam on
under M4 in G1, and run every rapid dark.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest
from pygcode import Line

import laser_fixtures as F
from cppr_fab.fabrication.laser import gcode_text, laser_job
from cppr_fab.fabrication.laser.dialects import PRESETS


@dataclass
class Grbl:
    """GRBL 1.1 laser-mode state and what the beam did."""

    motion: str = "G0"  # power-up default
    spindle: str = "M5"
    s: float = 0.0
    events: list = field(default_factory=list)  # (kind, beam_on, details)

    def beam(self, moving: bool) -> bool:
        """Is the laser powered now (laser_mode.md)?"""
        if self.motion not in ("G1", "G2", "G3") or self.s <= 0 or self.spindle == "M5":
            return False
        return self.spindle == "M3" or moving  # M4: only while moving

    def run(self, text: str) -> "Grbl":
        for lineno, raw in enumerate(text.splitlines(), 1):
            block = Line(raw).block
            moved, dwell = False, None
            for w in block.words:
                if w.letter == "S":
                    self.s = float(w.value)
                elif w.letter == "M" and int(w.value) in (3, 4, 5):
                    self.spindle = f"M{int(w.value)}"
            for g in block.gcodes:
                name = type(g).__name__
                if name in ("GCodeRapidMove", "GCodeLinearMove", "GCodeArcMoveCW", "GCodeArcMoveCCW"):
                    self.motion = {"GCodeRapidMove": "G0", "GCodeLinearMove": "G1", "GCodeArcMoveCW": "G2",
                                   "GCodeArcMoveCCW": "G3"}[name]
                    moved = moved or bool(g.params)  # G0/G1 without axis words: modal only
                elif name == "GCodeDwell":
                    dwell = float(g.P)
            if moved:
                self.events.append(("move", self.beam(True), (lineno, self.motion, self.spindle)))
            if dwell is not None:
                self.events.append(("dwell", self.beam(False), (lineno, self.motion, self.spindle, dwell)))
            # standing between blocks: only a pierce (the next block a dwell) may leave the beam on
            self.events.append(("stand", self.beam(False), (lineno, self.motion, self.spindle)))
        return self


def _check(text: str, job) -> None:
    g = Grbl().run(text)
    ev = g.events
    dwells = [e for e in ev if e[0] == "dwell"]
    s = job.settings
    assert len(dwells) == len(job.notches)  # one pierce per notch, marks have none
    for kind, on, (lineno, motion, spindle, seconds) in dwells:
        assert on and motion == "G1" and spindle == "M3", f"line {lineno}: the pierce dwell fires nothing"
        assert seconds == s.pierce_s
    for i, (kind, on, info) in enumerate(ev):
        if kind == "stand" and on and s.laser_on_code == "M4":
            # lit and standing: only at a pierce, the block before its dwell or the dwell itself
            # (the next block, M4, darkens it); M3 cutting stays lit between its moves by choice
            assert ev[i + 1][0] == "dwell" or ev[i - 1][0] == "dwell", \
                f"line {info[0]}: the beam stands on outside a pierce"
        if kind == "move":
            lineno, motion, spindle = info
            if motion == "G0":
                assert not on, f"line {lineno}: a lit rapid"
            elif on:
                assert spindle == s.laser_on_code, f"line {lineno}: cuts under {spindle}"
    lit = [e for e in ev if e[0] == "move" and e[1]]
    dark_feeds = [e for e in ev if e[0] == "move" and not e[1] and e[2][1] == "G1"]
    path_moves = sum(len(p.points) - 1 for p in job.beam_paths()) + len(job.marks)
    assert len(lit) == path_moves  # every contour, lead-in, overlap and mark move is cut
    assert dark_feeds == []


@pytest.mark.parametrize("tube", ["outer", "inner"])
@pytest.mark.parametrize("case", [
    {},  # A axis, inverse time
    {"rotary_axis": "Y", "feed_mode": "surface"},  # stock GRBL: the rotary in place of Y
])
def test_grbl_program_fires_its_pierces_and_cuts_as_grbl_reads_it(case, tube):
    design = F.table1(controller="grbl", **case)
    text = gcode_text(design, tube)
    _check(text, laser_job(design, tube))
    header = " ".join(ln[1:-1] for ln in text.splitlines() if ln.startswith("("))
    assert "pierces under M3 constant power during the G4 dwell, then cuts under M4 dynamic power" in " ".join(
        header.split())


def test_grbl_with_m3_cuts_at_constant_power_and_still_pierces():
    design = F.table1(controller="grbl", laser_on_code="M3")
    job = laser_job(design, "outer")
    text = gcode_text(design, "outer")
    _check(text, job)
    assert "\nM4" not in text


def test_the_interpreter_sees_the_defect():
    """The program as written before (G0, M4, dwell) pierces nothing; a lit G0 and a lit stand are seen."""
    old = "G21 G90 G94\nG0 X1 A0\nM4 S800\nG4 P0.3\nG1 X2 A0 F100\nM5\n"
    g = Grbl().run(old)
    (dwell,) = [e for e in g.events if e[0] == "dwell"]
    assert dwell[1] is False
    assert [e[1] for e in g.events if e[0] == "move"] == [False, True]
    g = Grbl().run("G1 F100\nM3 S800\nG0 X5\n")  # G0 darkens even under M3
    assert [e[1] for e in g.events if e[0] == "move"] == [False]
    assert [e[1] for e in g.events if e[0] == "stand"] == [False, True, False]


@pytest.mark.parametrize("controller", [c for c in PRESETS if c != "grbl"])
def test_other_dialects_keep_their_pierce(controller):
    """LinuxCNC drives the laser as its spindle: M3 S turns the output on whatever the motion mode,
    so laser on + G4 after the rapid pierces; its program has no G1-without-motion block."""
    design = F.table1(controller=controller)
    text = gcode_text(design, "outer")
    body = [ln for ln in text.splitlines() if not ln.startswith("(")]
    i = body.index("G4 P0.3")
    assert body[i - 1] == "M3 S80" and body[i - 2].startswith("G0 ")
    assert not any(ln.startswith("G1 F") for ln in body)
