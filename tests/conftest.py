import atexit
import os
import shutil
import tempfile

# OpenBLAS's own threads (numpy's and scipy's, two on two cores) are woken for every small call of
# the Young-Dupre slab relaxations (meniscus.young_dupre, L-BFGS-B), and they wait on the cores the
# simulations' helper threads hold: a scene with a contact_angle took 5 to 25 s to load instead of
# 1 to 8. One BLAS thread gives the same bits (the calls are small); set before numpy is imported,
# and inherited by the command lines the tests start.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

# Set-up results kept between runs (meniscus.io.result_cache) go to this test process's own folder:
# no test reads what a user's runs or another checkout left there.
_results = tempfile.mkdtemp(prefix="meniscus-tests-")
os.environ["MENISCUS_CACHE_DIR"] = _results
atexit.register(shutil.rmtree, _results, ignore_errors=True)

import warp as wp  # noqa: E402

wp.config.quiet = True
wp.config.enable_backward = False  # the tests' own kernels are never differentiated either
wp.init()
