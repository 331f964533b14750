"""The device a run uses and its machinery, chosen once (meniscus.backend explains the choices)."""

from __future__ import annotations

import warp as wp

from meniscus.backend import cpu_pair_loops, cpu_recursion
from meniscus.backend.graphs import StepGraphs
from meniscus.backend.parallel import Launcher, default_threads
from meniscus.backend.warp_start import init_warp
from meniscus.scene import SceneError


def resolve_device(requested: str) -> str:
    """'auto' means CUDA when available; an unavailable device is a SceneError."""
    init_warp()
    if requested == "auto":
        return "cuda:0" if wp.is_cuda_available() else "cpu"
    if requested == "cpu":
        return "cpu"
    if not wp.is_cuda_available():
        raise SceneError(f"device {requested!r}: no CUDA device is available here (use 'cpu' or 'auto')")
    try:
        return str(wp.get_device(requested))
    except (RuntimeError, ValueError):
        raise SceneError(f"device {requested!r}: no such device") from None


def set_atomic_order(device: str, deterministic: bool, modules: tuple) -> None:
    """On CUDA, floating-point atomic sums (the objective, the net residual) add up in any order, so
    two runs can part after a line-search decision flips; Warp's deterministic mode fixes the order.
    CPU kernels run serially and are always repeatable, so the CPU build is left as it is."""
    if not device.startswith("cuda"):
        return
    mode = wp.DeterministicMode.RUN_TO_RUN if deterministic else wp.DeterministicMode.NOT_GUARANTEED
    for module in modules:
        wp.set_module_options({"deterministic": mode}, module=module)


def step_modules() -> tuple:
    """The modules whose kernels a step launches."""
    from meniscus import emitters, health, motion, neighbors, time_step, viscosity, wetness
    from meniscus.minimize import lbfgs, line_search
    from meniscus.objective import pair_sums, solid_terms, total

    return (time_step, total, solid_terms, pair_sums, viscosity, line_search, lbfgs, cpu_recursion, health, neighbors,
            emitters, wetness, motion)


class Backend:
    """A device and the machinery a run uses on it (see the module's docstring)."""

    def __init__(self, device: str, threads: int | None, graph: str, deterministic: bool) -> None:
        """`device` as a scene names it (auto, cpu, cuda, cuda:N); `threads` (CPU only, None or 0:
        one per core); `graph` the scene's simulation.graph."""
        self.device = resolve_device(device)
        self.cpu = self.device == "cpu"
        set_atomic_order(self.device, deterministic, step_modules())
        self.launch = Launcher(self.device, threads or default_threads())
        self.graphs = StepGraphs(self.launch, graph)
        for module in step_modules():  # compiled here, never by two launching threads at once
            wp.load_module(module, device=self.device)
        self.density_pairs = cpu_pair_loops.density_pairs_cpu if self.cpu else cpu_pair_loops.density_pairs
        self.gradient_pairs = cpu_pair_loops.gradient_pairs_cpu if self.cpu else cpu_pair_loops.gradient_pairs
        self.xsph_pairs = cpu_pair_loops.xsph_pairs_cpu if self.cpu else cpu_pair_loops.xsph_pairs
        self.recursion = cpu_recursion.two_loops_in_turn if self.cpu else None  # else per particle (minimize.lbfgs)
        self.half_pairs = self.cpu  # each pair listed once, both sides summed (meniscus.neighbors)
        self.lists_kept = self.cpu  # lists kept over steps within a slack; CUDA rebuilds every step
