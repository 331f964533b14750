"""The optional parts of meniscus and the packages each needs (the extras of pyproject.toml).

`pip install meniscus` installs what simulating, PLY and VTK frames, `contact-angle` and a local
`sweep` need. Everything else is an extra, checked with `require` before the work starts, so that a
missing one is a single line naming the extra to install instead of an ImportError deep in a run.
"""

from __future__ import annotations

import importlib

# extra -> the modules it provides (as imported), and what needs it; kept in step with pyproject.toml
EXTRAS: dict[str, tuple[tuple[str, ...], str]] = {
    "render": (("mitsuba", "pysplashsurf", "imageio", "imageio_ffmpeg", "PIL", "matplotlib"),
               "pictures and movies (`meniscus render`), surfaces (`export --surfaces`), snapshots"),
    "usd": (("pxr",), "USD stages (`--format usd`)"),
    "dask": (("dask.distributed",), "sweeps on a Dask cluster (`sweep --scheduler`)"),
    "view": (("viser",), "the viewer in the browser (`meniscus view`, `run --view`)"),
}


class MissingExtra(ImportError):
    """An optional part was asked for and a package of its extra is not installed.

    `needed_for` names what asked (an option such as "--format usd"); the message is one line."""

    def __init__(self, extra: str, module: str, needed_for: str | None = None) -> None:
        self.extra, self.module, self.needed_for = extra, module, needed_for
        super().__init__(f"needs the {extra} extra ({module} is not installed): pip install 'meniscus[{extra}]'",
                         name=module)


def require(extra: str, *modules: str, needed_for: str | None = None) -> None:
    """Import `modules` (default: every module of `extra`), or raise MissingExtra for the first missing one.

    Importing, not just finding, the module: a package that is present but broken (e.g. a wheel for
    another Python) fails here too, with the same line, instead of later mid-run."""
    if extra not in EXTRAS:
        raise ValueError(f"unknown extra {extra!r}")
    for module in modules or EXTRAS[extra][0]:
        try:
            importlib.import_module(module)
        except ImportError:
            raise MissingExtra(extra, module, needed_for) from None
