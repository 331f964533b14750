"""How a check reports: each measured value beside its threshold, then one verdict line and the exit code.

A check builds a `Verdict`, calls `expect` once per figure it holds to, and ends with `finish()`,
which prints `PASS name` or `FAIL name: ...` and exits 1 when any figure falls short (so a check run
alone, `python -m validation.checks.NAME`, fails like an assertion). Every line a verdict prints
starts with the check's name, so that `python -m validation.checks` can gather them into its summary.
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass, field


@dataclass
class Figure:
    what: str
    value: float
    goal: str
    passed: bool


@dataclass
class Verdict:
    name: str
    figures: list[Figure] = field(default_factory=list)
    details: dict = field(default_factory=dict)

    def expect(self, what: str, value: float, *, at_most: float | None = None, at_least: float | None = None,
               unit: str = "", digits: int = 3) -> bool:
        """Hold `value` to `at_most` and/or `at_least` (NaN never passes); print it beside its goal."""
        goals = ([f"<= {at_most:.{digits}g}{unit}"] if at_most is not None else []) + \
                ([f">= {at_least:.{digits}g}{unit}"] if at_least is not None else [])
        passed = (not math.isnan(value) and (at_most is None or value <= at_most)
                  and (at_least is None or value >= at_least))
        return self._add(Figure(what, value, " and ".join(goals), passed), f"{value:.{digits}g}{unit}")

    def expect_true(self, what: str, holds: bool, shown: str) -> bool:
        """A condition that is not a number (e.g. an order), shown as `shown`."""
        return self._add(Figure(what, float(holds), "holds", bool(holds)), shown)

    def _add(self, figure: Figure, shown: str) -> bool:
        self.figures.append(figure)
        mark = "ok  " if figure.passed else "FAIL"
        print(f"  {self.name}: {mark} {figure.what}: {shown} (goal {figure.goal})", flush=True)
        return figure.passed

    def finish(self) -> None:
        """Print the details as one JSON line and the verdict; exit 1 if any figure fell short."""
        if self.details:
            print(json.dumps({"check": self.name, **self.details}, default=float), flush=True)
        failed = [f.what for f in self.figures if not f.passed]
        if not self.figures:
            failed = ["no figure was measured"]
        if failed:
            print(f"FAIL {self.name}: {'; '.join(failed)}", flush=True)
            sys.exit(1)
        print(f"PASS {self.name}", flush=True)
