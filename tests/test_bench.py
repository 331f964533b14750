"""`meniscus bench --against`: two trees alternated in one run, and the ratio of their times.

The schedule and the arithmetic are checked on fake workers whose block times come from a clock
that drifts (no wall-clock asserts); the command itself on the smallest case, against this tree.
"""

import json
import tomllib
from pathlib import Path

import pytest

from meniscus.bench import alternate, cases, ratio_summary, select, toml_value
from tests.helpers import meniscus

ROOT = Path(__file__).resolve().parents[1]


class DriftingMachine:
    """Every block run on it takes its worker's cost times a speed factor that grows by `drift`
    per block run so far: a machine that gets slower at a steady rate."""

    def __init__(self, drift: float) -> None:
        self.drift = drift
        self.blocks = 0
        self.order: list[str] = []


class FakeWorker:
    def __init__(self, name: str, cost_per_step: float, iterations_per_step: int, machine: DriftingMachine) -> None:
        self.name, self.cost, self.iterations, self.machine = name, cost_per_step, iterations_per_step, machine

    def run(self, steps: int) -> tuple[float, int]:
        seconds = steps * self.cost * (1.0 + self.machine.drift * self.machine.blocks)
        self.machine.blocks += 1
        self.machine.order.append(self.name)
        return seconds, steps * self.iterations


def test_alternating_rounds_cancel_a_steady_drift():
    """A tree 10% slower on a machine slowing by 10% per block measures 1.10 when the rounds
    alternate their order (A B B A: each tree sees the same mean speed), where repeating A B would
    measure 1.10 * 2.4 / 2.2 = 1.20."""
    machine = DriftingMachine(drift=0.1)
    workers = {"this": FakeWorker("this", 0.010, 6, machine), "other": FakeWorker("other", 0.011, 7, machine)}
    blocks = alternate(workers, rounds=4, steps=5)
    assert machine.order == ["this", "other", "other", "this"] * 2
    row = ratio_summary(blocks["this"], blocks["other"], steps=5)
    assert row["ratio"] == pytest.approx(1.1, abs=1e-4)
    assert row["rounds"] == 4 and row["steps_per_round"] == 5
    assert row["this_iterations_per_step"] == 6 and row["other_iterations_per_step"] == 7
    # round 0: this at speed 1.0, other at 1.1; round 1: other at 1.2, this at 1.3
    assert row["round_ratio_max"] == pytest.approx(1.1 * 1.1, abs=1e-4)
    assert row["round_ratio_min"] == pytest.approx(1.1 * 1.2 / 1.3, abs=1e-4)


def test_ratio_summary_arithmetic():
    this = [(0.10, 30), (0.12, 34)]
    other = [(0.11, 30), (0.12, 36)]
    row = ratio_summary(this, other, steps=10)
    assert row["this_ms_per_step"] == pytest.approx(11.0) and row["other_ms_per_step"] == pytest.approx(11.5)
    assert row["ratio"] == pytest.approx(0.23 / 0.22, abs=1e-4)
    assert row["round_ratio_min"] == pytest.approx(1.0) and row["round_ratio_max"] == pytest.approx(1.1)
    assert row["this_iterations_per_step"] == pytest.approx(3.2) and row["other_iterations_per_step"] == pytest.approx(3.3)
    with pytest.raises(ValueError):
        ratio_summary(this, other[:1], steps=10)
    with pytest.raises(ValueError):
        ratio_summary([], [], steps=10)


def test_cases_are_selected_by_comma_separated_prefixes():
    names = [c.name for c in select(cases(10_000, 1_000), "droplet, teardrops when_moved,particles")]
    assert names == ["droplet", "teardrops when_moved", "particles 1000", "particles 10000"]
    assert select(cases(), "nothing") == []
    assert len(select(cases(), None)) == len(list(cases()))


def test_overrides_are_written_as_toml_that_reads_back():
    value = {"fluid": [{"shape": "sphere", "radius": 0.006, "center": [0.1, -1e-5, 3.0]}], "n": 4,
             "update": "when_moved", "container": True, "path": 'C:\\a "b"'}
    text = "\n".join(f"{k} = {toml_value(v)}" for k, v in value.items())
    assert tomllib.loads(text) == value


def test_against_compares_two_trees_in_one_run(tmp_path: Path):
    out = tmp_path / "ratio.json"
    res = meniscus("bench", "--only", "particles", "--max-particles", "1000", "--steps", "1", "--rounds", "2",
                   "--threads", "1", "--against", str(ROOT), "--out", str(out))
    assert res.returncode == 0, res.stderr
    rows = json.loads(out.read_text())
    assert [r["case"] for r in rows] == ["particles 1000"] and "other/this" in res.stdout
    row = rows[0]
    assert row["particles"] == row["other_particles"] == 1000 and row["rounds"] == 2 and row["threads"] == 1
    assert row["ratio"] > 0 and row["round_ratio_min"] <= row["ratio"] <= row["round_ratio_max"]
    # the same code on the same case: the same descent in both trees
    assert row["this_iterations_per_step"] == row["other_iterations_per_step"] > 0


def test_a_tree_that_cannot_run_the_case_is_one_line(tmp_path: Path):
    tree = tmp_path / "broken"
    (tree / "meniscus").mkdir(parents=True)
    (tree / "scenes").mkdir()
    (tree / "meniscus" / "__init__.py").write_text("raise ImportError('this tree is broken on purpose')\n")
    res = meniscus("bench", "--only", "droplet", "--steps", "1", "--rounds", "1", "--against", str(tree))
    assert res.returncode == 1
    assert len(res.stderr.strip().splitlines()) == 1 and "broken on purpose" in res.stderr and "Traceback" not in res.stderr


@pytest.mark.parametrize("args, word", [
    (("--against", "/nonexistent/tree"), "--against"),
    (("--only", "nothing"), "--only"),
    (("--rounds", "0"), "--rounds"),
    (("--threads", "0"), "--threads"),
])
def test_bad_bench_input_is_one_line(args, word):
    res = meniscus("bench", *args)
    assert res.returncode == 2 and word in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_a_tree_of_either_scene_layout_is_accepted(tmp_path: Path):
    """--against may name a checkout from before the scenes were package data (scenes/ at its top)."""
    from meniscus.bench import SCENES, THIS_TREE, BenchError, check_tree, scenes_of

    assert scenes_of(THIS_TREE) == SCENES and (SCENES / "droplet.toml").is_file()
    old = tmp_path / "old"
    (old / "meniscus").mkdir(parents=True)
    (old / "meniscus" / "__init__.py").write_text("")
    with pytest.raises(BenchError):
        check_tree(old)
    (old / "scenes").mkdir()
    assert check_tree(old) == old.resolve() and scenes_of(old) == old.resolve() / "scenes"
