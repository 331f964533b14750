"""Where a run's kernels run, chosen in one place: the CPU or a CUDA device.

The kernels are the same on both, except where the CPU has faster machinery of its own:
  - the pair loops of the density, gradient and XSPH passes in C++ that LLVM vectorises
    (meniscus.backend.cpu_pair_loops), where CUDA runs Warp's loops;
  - the L-BFGS recursion in one launch (meniscus.backend.cpu_recursion), where CUDA launches it
    per particle and per stored pair;
  - neighbour lists with each pair listed once and kept over steps within a slack (half lists,
    meniscus.neighbors), where CUDA rebuilds full lists every step;
  - per-particle launches shared between threads by a native crew, recorded once and replayed
    (meniscus.backend.parallel), and captured step graphs replayed in native code
    (meniscus.backend.graphs), which CUDA captures as CUDA graphs.
`Backend` (meniscus.backend.device) holds the device's choice of each, so nothing else asks
which device it runs on.
The Warp version this relies on is checked here alone (meniscus.backend.parallel.
direct_calls_supported).
"""
