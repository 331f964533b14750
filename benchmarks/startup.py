"""Start-up as a user meets it: whole processes of `python -m meniscus --help`, of the droplet's
first frame (`python -m meniscus run droplet --out TMP --frames 1`, which exits once frame 1 is
written) and of a scene whose solid asks for a contact angle, up to its frame 0 (its set-up: the
droplet without adhesion, validation/droplet_by_angle.toml, asked 60 degrees), each timed from
launch to exit.

Run: .venv/bin/python -m benchmarks.startup [--rounds N] [--against TREE]
Each command runs once untimed per tree first, so that the Warp kernel cache, the set-up results
kept between runs (meniscus.io.result_cache) and the bytecode are warm, as they are for every run
after a user's first. With --against, the two trees' processes
alternate (A B, B A, ...), so that a machine whose speed drifts costs both alike; the ratio is the
other tree's median over this one's. Each row also gives the processes' CPU time (user + system,
all threads): on a machine shared with other work it moves less than the wall time does. Python's own bytecode writing is left on in the children even
where the environment turns it off, since an installed package has its bytecode.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path

from benchmarks.processes import timed

ROOT = Path(__file__).resolve().parents[1]


def commands(out: Path) -> dict[str, list[str]]:
    return {"--help": ["-m", "meniscus", "--help"],
            "droplet, first frame": ["-m", "meniscus", "run", "droplet", "--out", str(out), "--frames", "1"],
            "contact_angle, set-up": ["-m", "meniscus", "run", "validation/droplet_by_angle.toml", "--set",
                                      "solid[0].contact_angle=60.0", "--out", str(out), "--frames", "0"]}


def launch(tree: Path, args: list[str]) -> tuple[float, float]:
    """Wall and CPU seconds from launch to exit of `python ARGS` with `tree` first on the path."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPATH"] = str(tree)
    try:
        wall, cpu, _ = timed([sys.executable, *args], env, cwd=tree)
    except RuntimeError as exc:
        raise SystemExit(f"{tree}: python {' '.join(args)} failed: {exc}") from None
    return wall, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=10, help="timed launches per command and tree")
    parser.add_argument("--against", type=Path, help="another checkout of meniscus, alternated with this one")
    options = parser.parse_args()
    trees = [ROOT] + ([options.against.resolve()] if options.against else [])
    with tempfile.TemporaryDirectory() as folder:
        for name, args in commands(Path(folder) / "run").items():
            times: dict[Path, list[tuple[float, float]]] = {tree: [] for tree in trees}
            for tree in trees:
                launch(tree, args)
            for r in range(options.rounds):
                for tree in trees if r % 2 == 0 else trees[::-1]:
                    times[tree].append(launch(tree, args))
            for tree in trees:
                wall, cpu = zip(*times[tree])
                print(f"{name:<22} {str(tree):<32} wall min {1e3 * min(wall):5.0f} median {1e3 * statistics.median(wall):5.0f} ms"
                      f", CPU min {1e3 * min(cpu):5.0f} median {1e3 * statistics.median(cpu):5.0f} ms  ({len(wall)} launches)")
            if options.against:
                ratio = [statistics.median(t) / statistics.median(s) for t, s in zip(zip(*times[trees[1]]), zip(*times[ROOT]))]
                print(f"{name:<22} other / this (medians): wall {ratio[0]:.2f}, CPU {ratio[1]:.2f}")


if __name__ == "__main__":
    main()
