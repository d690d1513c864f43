"""Errors a user can act on. The CLI turns every one of them into exit code 2 and a message.

A :class:`DesignError` carries every problem found, each naming the design-file field (a JSON
path such as ``notches.rows[3].g_outer``), the offending value and the allowed range, so a user
fixes the file in one pass instead of one error per run.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a design: the field, its value and what is allowed."""

    field: str
    message: str
    value: Any = None

    def __str__(self) -> str:
        shown = "" if self.value is None else f" (got {self.value!r})"
        return f"{self.field}: {self.message}{shown}"


class DesignError(Exception):
    """The design file is invalid: wrong keys, types or values out of range."""

    kind = "invalid design"

    def __init__(self, problems: list[Problem] | Problem, more: int = 0):
        self.problems = [problems] if isinstance(problems, Problem) else list(problems)
        self.more = more  # problems found but not listed (a file with a million bad rows lists a few)
        super().__init__(self.format())

    def format(self) -> str:
        lines = [f"{self.kind}: {len(self.problems) + self.more} problem(s)"]
        lines += [f"  - {p}" for p in self.problems]
        if self.more:
            lines.append(f"  … and {self.more} more (the first {len(self.problems)} are listed)")
        return "\n".join(lines)


class OptionError(DesignError):
    """A command-line option is invalid for this design (e.g. a notch list past its notch count):
    reported and exited on as a design problem, but named as the option it is."""

    kind = "invalid option"


class InfeasibleDesign(DesignError):
    """The design is well-formed but cannot be realised (strain, self-contact, fit, geometry)."""

    kind = "infeasible design"
