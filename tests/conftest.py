import warp as wp

wp.config.quiet = True
wp.config.enable_backward = False  # the tests' own kernels are never differentiated either
wp.init()
