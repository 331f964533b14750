"""Run every check, each in its own process, then one summary; exit 1 when a check fell short.

A check that fails or crashes does not stop the others: all run, and the verdict comes at the end.
A check in KNOWN_FAILURES is reported as a known failure with its issue and does not fail the
run; if it passes, the run fails, so that the entry is removed once the issue is done.

Run: python -m validation.checks [NAME ...]   (default: all, in the order of CHECKS; about 70 min on 2 cores, 45 of them contact_angle_starts)
"""

from __future__ import annotations

import subprocess
import sys
import time

# name, arguments: the figures of VALIDATION.md's table
CHECKS = (
    ("surface_energy", ()),
    ("resting_column", ("2.0",)),
    ("dam_break", ()),
    ("cube_to_sphere", ("60",)),
    ("plane_triangles", ()),
    ("sessile_drop", ()),
    ("contact_angle_starts", ()),
    ("rayleigh", ()),
    ("stress", ("100", "1")),
)
KNOWN_FAILURES = {
    "contact_angle_starts": "issue 31: at 150 degrees the shipped liquid's placed drop rests about 10 low and "
                            "water's pancake jumps off the plate; water's pancake at 60 stops short",
}


def run(name: str, args: tuple[str, ...]) -> tuple[int, float, list[str]]:
    """Run one check, passing its output through; (exit code, seconds, its figure lines)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", f"validation.checks.{name}", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    figures = []
    for line in proc.stdout:
        print(line, end="", flush=True)
        if line.startswith(f"  {name}: ok") or line.startswith(f"  {name}: FAIL"):
            figures.append(line.rstrip())
    return proc.wait(), time.perf_counter() - t0, figures


def main(names: list[str]) -> int:
    known = dict(CHECKS)
    unknown = [n for n in names if n not in known]
    if unknown:
        print(f"no such check: {', '.join(unknown)} (checks: {', '.join(known)})")
        return 2
    results = []
    for name in names or list(known):
        print(f"== {name}", flush=True)
        results.append((name, *run(name, known[name])))
    print("\n== summary")
    bad = 0
    for name, code, seconds, figures in results:
        if code == 0 and name in KNOWN_FAILURES:
            status, bad = "PASSED, but listed as a known failure: remove it from KNOWN_FAILURES", bad + 1
        elif code == 0:
            status = "pass"
        elif name in KNOWN_FAILURES:
            status = f"KNOWN FAILURE ({KNOWN_FAILURES[name]})"
        else:
            status, bad = ("FAIL" if code == 1 else f"ERROR (exit {code})"), bad + 1
        print(f"{name}: {status}, {seconds:.0f} s")
        for line in figures:
            print(line)
    print(f"{bad} of {len(results)} checks failed" if bad else
          f"all {len(results)} checks passed or failed as known")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
