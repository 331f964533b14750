"""The shipped scenes: each loads as it is; the teardrops scene's tears start on the face."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import warp as wp

from meniscus.scene import Scene
from meniscus.seeding import inside_closed_mesh
from meniscus.simulation import Simulation, _distance_to_mesh

SCENES = sorted((Path(__file__).parent.parent / "scenes").glob("*.toml"))


def test_the_required_scenes_are_shipped():
    assert {"droplet", "teardrops", "cube_to_sphere"} <= {p.stem for p in SCENES}


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_every_shipped_scene_loads(path):
    Scene.load(path)


def test_teardrops_emits_at_the_eyes_outside_the_skin_and_the_tears_stay_out_of_the_head():
    sim = Simulation(Scene.load(Path(__file__).parent.parent / "scenes" / "teardrops.toml"))
    face = sim.solids.solids[0]
    assert len(face.faces) >= 60_000 and face.closed
    centres = np.array([n.center for n in sim.sources.nozzles])
    gaps = wp.zeros(len(centres), dtype=float)
    wp.launch(_distance_to_mesh, len(centres), [wp.array(centres, dtype=wp.vec3), sim.solids.mesh.id, 0.1, gaps])
    assert np.all((gaps.numpy() > 1.5e-3) & (gaps.numpy() < 3e-3))
    assert not inside_closed_mesh(face.vertices, face.faces, centres).any()
    assert all(n.normal[2] < -0.9 for n in sim.sources.nozzles)  # pointing down the face
    sim.advance(3)
    x = sim.positions()
    assert len(x) > 0 and not inside_closed_mesh(face.vertices, face.faces, x).any()
    assert sim.wet.per_solid()["face"].max() > 0.0  # the first tears touch the skin
