"""Check results as one line each, and their counts: what ``check``, ``build`` and the robot's
report.md print for every warning and failure.

A line is ``STATUS CODE rule [segment k | robot] [notch j]: message``. Most per-notch messages
already begin with ``notch j:``; the line names the notch once. Pure formatting of the check
dicts of :meth:`cppr_fab.checks.Check.to_dict` (report.json's form); no I/O.
"""

from __future__ import annotations

import re
from typing import Iterable

__all__ = ["BUILD_ONLY_CODES", "STATUSES", "check_line", "counts", "summary", "build_summary", "problem_lines"]

STATUSES = ("pass", "warn", "fail")

#: checks that judge the files a build writes (C610: every tube mesh; C611: every laser file read
#: back against its mesh), which ``cppr-fab check`` has no files for; a build's counts exceed
#: check's by exactly these.
BUILD_ONLY_CODES = frozenset({"C610", "C611"})


def _message(message: str, notch: int | None) -> str:
    """``message`` without its leading ``notch j:`` when the line names notch j already."""
    if notch is None:
        return message
    return re.sub(rf"^notch {int(notch)}:\s*", "", message)


def check_line(c: dict, segment: int | str | None = None) -> str:
    """One line for check dict ``c``. ``segment``: the 1-based segment of a robot, "robot" for a
    cross-segment check, None for a single tube pair."""
    where = "" if segment is None else (" robot" if segment == "robot" else f" segment {segment}")
    notch = c.get("notch")
    if notch is not None:
        where += f" notch {notch}"
    return f"{c['status'].upper():4} {c['code']} {c['name']}{where}: {_message(c['message'], notch)}"


def problem_lines(rows: Iterable[tuple[int | str | None, dict]]) -> list[str]:
    """The lines of every warning and failure among (segment, check dict) rows, in their order."""
    return [check_line(c, k) for k, c in rows if c["status"] != "pass"]


def counts(statuses: Iterable[str]) -> dict[str, int]:
    """{"pass": n, "warn": n, "fail": n}."""
    statuses = list(statuses)
    return {s: statuses.count(s) for s in STATUSES}


def summary(statuses: Iterable[str]) -> str:
    """One line of check counts, e.g. ``142 pass, 3 warn, 1 fail``."""
    return ", ".join(f"{n} {s}" for s, n in counts(statuses).items())


def build_summary(checks: Iterable[dict]) -> str:
    """A build's counts over every check it ran, saying how many of them ``check`` cannot run."""
    checks = list(checks)
    extra = [c for c in checks if c["code"] in BUILD_ONLY_CODES]
    line = summary(c["status"] for c in checks)
    if not extra:
        return line
    codes = ", ".join(sorted({c["code"] for c in extra}))
    rest = summary(c["status"] for c in checks if c["code"] not in BUILD_ONLY_CODES)
    return (f"{line} ({len(extra)} of them, {codes}, judge the written files, which 'cppr-fab check' has no files "
            f"for; without them {rest}, as check counts)")
