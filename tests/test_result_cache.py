"""Set-up results kept on disk (meniscus.io.result_cache): a contact angle's adhesion is computed
once, a later process reads the very float without loading scipy, and any change to the code,
a broken file or an unwritable folder only means computing it again."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass

import pytest

from meniscus.io import result_cache
from meniscus.io.result_cache import ResultCache, kept

LOAD = """
import sys
from meniscus.scene import Scene
scene = Scene.from_dict({"surface_tension": {"sigma": 0.072}, "simulation": {"particle_spacing": 0.0025},
                         "fluid": [{"shape": "sphere", "radius": 0.01}],
                         "solid": [{"shape": "plane", "size": [0.1, 0.1], "contact_angle": 70.0}]})
print(repr(scene.solid_adhesion(0)), "scipy" in sys.modules)
"""


def load_in_a_process(cache: str) -> tuple[str, bool]:
    done = subprocess.run([sys.executable, "-c", LOAD], capture_output=True, text=True, timeout=600,
                          env={**os.environ, "MENISCUS_CACHE_DIR": cache})
    assert done.returncode == 0, done.stderr
    adhesion, scipy = done.stdout.split()
    return adhesion, scipy == "True"


def test_a_later_process_reads_the_same_adhesion_without_scipy(tmp_path):
    first, computed = load_in_a_process(str(tmp_path))
    assert computed and len(list(tmp_path.glob("interfaces-*.json"))) == 1
    again, loaded = load_in_a_process(str(tmp_path))
    assert again == first and not loaded
    fresh, _ = load_in_a_process(result_cache.OFF)
    assert fresh == first  # the same bits as a computation without any cache
    assert len(list(tmp_path.iterdir())) == 1  # off writes nothing


def counting_cache(name: str = "squares") -> tuple[ResultCache, type]:
    """A cache, as a new process sees it (nothing read yet), and a model whose kept method counts its calls."""
    cache = ResultCache(name, ("meniscus.io.result_cache",))

    @dataclass(frozen=True)
    class Model:
        scale: float

        @kept(cache)
        def value(self, x: float) -> float:
            Model.calls += 1
            return self.scale * x * x

    Model.calls = 0
    return cache, Model


def test_kept_results_are_keyed_by_the_fields_and_the_arguments(tmp_path, monkeypatch):
    monkeypatch.setenv("MENISCUS_CACHE_DIR", str(tmp_path))
    cache, Model = counting_cache()
    assert Model(2.0).value(3.0) == 18.0 and Model.calls == 1
    assert Model(2.0).value(3.0) == 18.0 and Model.calls == 1
    assert Model(2.0).value(0.1) == pytest.approx(0.02) and Model.calls == 2
    assert Model(3.0).value(3.0) == 27.0 and Model.calls == 3
    _, again = counting_cache()  # a new process's view: the file alone
    assert again(2.0).value(0.1) == Model(2.0).value(0.1) and again.calls == 0
    monkeypatch.setenv("MENISCUS_CACHE_DIR", str(tmp_path / "elsewhere"))  # moved: nothing kept there yet
    assert Model(2.0).value(3.0) == 18.0 and Model.calls == 4


def test_a_change_to_the_code_starts_a_new_file(tmp_path, monkeypatch):
    monkeypatch.setenv("MENISCUS_CACHE_DIR", str(tmp_path))
    cache, Model = counting_cache()
    Model(1.0).value(2.0)
    monkeypatch.setattr(result_cache, "code_digest", lambda modules: "changed")
    _, after = counting_cache()
    assert after(1.0).value(2.0) == 4.0 and after.calls == 1
    assert len(list(tmp_path.glob("squares-*.json"))) == 2


def test_a_broken_file_or_an_unwritable_folder_only_means_computing(tmp_path, monkeypatch):
    monkeypatch.setenv("MENISCUS_CACHE_DIR", str(tmp_path))
    cache, Model = counting_cache()
    cache.path().write_text("{not json")
    assert Model(1.0).value(3.0) == 9.0 and Model.calls == 1
    assert list(json.loads(cache.path().read_text()).values()) == [9.0]  # written anew, whole
    blocked = tmp_path / "a file"
    blocked.write_text("")
    monkeypatch.setenv("MENISCUS_CACHE_DIR", str(blocked / "below"))
    _, Model = counting_cache()
    assert Model(1.0).value(3.0) == 9.0 and Model.calls == 1
    assert not list(tmp_path.glob("**/*.tmp"))
