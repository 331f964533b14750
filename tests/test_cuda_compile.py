"""Every Warp module of meniscus compiles for CUDA, also where no GPU is present: Warp's NVRTC
compiles them to PTX for an H100's sm_90 without a driver. The CUDA path's kernels then at least
build here; tests/test_cuda.py runs them where a GPU is."""

from __future__ import annotations

import importlib
import pkgutil
from pathlib import Path

import pytest
import warp as wp

import meniscus
from meniscus.backend.warp_start import init_warp

init_warp()
NVRTC_ARCHS = getattr(getattr(wp._src.context, "runtime", None), "nvrtc_supported_archs", set())  # Warp 1.20


def modules_with_kernels() -> list:
    """The meniscus modules that define Warp kernels (imported, so their kernels are registered)."""
    found = []
    for info in pkgutil.walk_packages(meniscus.__path__, "meniscus."):
        module = importlib.import_module(info.name)
        if any(isinstance(value, wp.Kernel) and value.module.name == info.name for value in vars(module).values()):
            found.append(module)
    return found


@pytest.mark.skipif(not NVRTC_ARCHS, reason="Warp's NVRTC is not available")
def test_every_module_compiles_for_cuda(tmp_path: Path):
    arch = 90 if 90 in NVRTC_ARCHS else max(NVRTC_ARCHS)
    modules = modules_with_kernels()
    names = {m.__name__ for m in modules}
    assert {"meniscus.time_step", "meniscus.objective.total", "meniscus.objective.pair_sums", "meniscus.minimize.line_search",
            "meniscus.minimize.lbfgs", "meniscus.backend.cpu_recursion", "meniscus.neighbors", "meniscus.backend.parallel"} <= names
    for module in modules:
        assert wp.compile_aot_module(module, arch=arch, module_dir=tmp_path, use_ptx=True), module.__name__
