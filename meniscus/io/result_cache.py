"""Results of slow, pure set-up computations kept on disk between runs.

A scene with a `contact_angle` turns the angle into the solid's adhesion by relaxing slabs of the
model's own liquid (meniscus.young_dupre): about a second of a run's set-up, paid again by every
process of a sweep. Those results depend only on the model's parameters, the angle, and the code
and libraries that compute them, so they are kept in a JSON file whose name is a digest of that
code and of numpy's and scipy's versions: any change to the code reads a fresh file, and a hit
returns the very float that was computed, so a run gives the same bits with or without its cache.

The files live in MENISCUS_CACHE_DIR, else $XDG_CACHE_HOME/meniscus, else ~/.cache/meniscus;
MENISCUS_CACHE_DIR=off computes everything anew. A cache that cannot be read or written is
ignored: the result is computed, as without one. Each process writes its own temporary file and
renames it over the cache, so a reader sees a whole file, and processes that write at once lose at
most each other's newest entries.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import importlib.util
import json
import os
import tempfile
from collections.abc import Callable
from dataclasses import astuple
from pathlib import Path

OFF = "off"


def cache_dir() -> Path | None:
    """Where the files are, or None when the cache is off."""
    given = os.environ.get("MENISCUS_CACHE_DIR")
    if given == OFF:
        return None
    if given:
        return Path(given)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "meniscus"


@functools.lru_cache(maxsize=None)
def code_digest(modules: tuple[str, ...]) -> str:
    """A digest of the source files of `modules` (found without importing them) and of the numpy
    and scipy versions."""
    h = hashlib.sha256()
    for name in modules:
        spec = importlib.util.find_spec(name)
        h.update(name.encode())
        h.update(Path(spec.origin).read_bytes())
    for library in ("numpy", "scipy"):
        h.update(f"{library} {importlib.metadata.version(library)}".encode())
    return h.hexdigest()[:20]


class ResultCache:
    """One JSON file of results, keyed by strings, for the code of `modules`."""

    def __init__(self, name: str, modules: tuple[str, ...]) -> None:
        self.name, self.modules = name, modules
        self._entries: dict = {}  # the files read so far, by path (the folder may be moved mid-process)

    def path(self) -> Path | None:
        folder = cache_dir()
        return None if folder is None else folder / f"{self.name}-{code_digest(self.modules)}.json"

    def _read(self, path: Path) -> dict:
        try:
            entries = json.loads(path.read_text())
        except (OSError, ValueError):
            return {}
        return entries if isinstance(entries, dict) else {}

    def get(self, key: str):
        """The kept result, or None."""
        path = self.path()
        if path is None:
            return None
        if path not in self._entries:
            self._entries[path] = self._read(path)
        return self._entries[path].get(key)

    def put(self, key: str, value) -> None:
        path = self.path()
        if path is None:
            return
        entries = self._read(path)  # what other processes wrote meanwhile
        entries[key] = value
        self._entries[path] = entries
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile("w", dir=path.parent, prefix=path.name, suffix=".tmp",
                                             delete=False) as fh:
                fh.write(json.dumps(entries, sort_keys=True))
        except OSError:
            return
        try:
            os.replace(fh.name, path)
        except OSError:
            Path(fh.name).unlink(missing_ok=True)


def kept(cache: ResultCache) -> Callable:
    """A method of a frozen dataclass whose result (a float or a bool) is kept in `cache`, keyed by
    the method, the instance's fields and the arguments (floats by repr, which round-trips)."""
    def wrap(method: Callable) -> Callable:
        @functools.wraps(method)
        def call(self, *args):
            key = repr((method.__name__, astuple(self), args))
            value = cache.get(key)
            if value is None:
                value = method(self, *args)
                cache.put(key, value)
            return value
        return call
    return wrap
