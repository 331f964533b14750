"""Sweeps: the grid, local processes, a Dask LocalCluster, and one table of results."""

import csv
import json
from pathlib import Path

import pytest

from meniscus.sweep import SweepError, expand_grid, run_sweep, split_values
from tests.helpers import SMALL_SCENE

SCENE = SMALL_SCENE.replace("frames = 2", "frames = 1").replace("0.02, 0.02, 0.02", "0.015, 0.015, 0.015")


def test_grid_and_values():
    assert split_values("1,[0,0,-1],3") == ["1", "[0,0,-1]", "3"]
    grid = expand_grid(["a=1,2", "b=x,y,z"])
    assert len(grid) == 6 and grid[0] == {"a": "1", "b": "x"}
    with pytest.raises(SweepError):
        expand_grid(["novalue"])


@pytest.fixture()
def scene(tmp_path: Path) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(SCENE)
    return path


def check_table(out: Path, n: int) -> None:
    rows = json.loads((out / "sweep.json").read_text())
    assert len(rows) == n and all(r["status"] == "completed" for r in rows)
    with open(out / "sweep.csv") as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == n and "solver.viscosity" in table[0]
    for r in rows:
        assert (out / r["run"] / "summary.json").is_file()


def test_local_processes(scene: Path, tmp_path: Path):
    out = tmp_path / "sweep"
    run_sweep(scene, ["solver.viscosity=0.0,0.05"], out, jobs=2)
    check_table(out, 2)
    resolved = [(out / f"run_{k:03d}" / "scene.toml").read_text() for k in range(2)]
    assert "viscosity = 0.0\n" in resolved[0] and "viscosity = 0.05\n" in resolved[1]


def test_dask_local_cluster(scene: Path, tmp_path: Path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        out = tmp_path / "dask"
        run_sweep(scene, ["solver.viscosity=0.01,0.03"], out, scheduler=cluster.scheduler_address)
    check_table(out, 2)


def test_bad_combination_is_refused_before_running(scene: Path, tmp_path: Path):
    from meniscus.scene import SceneError

    with pytest.raises(SceneError):
        run_sweep(scene, ["solver.viscosity=0.01,2.0"], tmp_path / "bad")
    assert not (tmp_path / "bad" / "run_000").exists()
