"""The minimiser each time step runs on the objective: a limited-memory quasi-Newton descent with
line search in a trust region (meniscus.minimize.descent), its direction (meniscus.minimize.lbfgs)
and its decisions on the device (meniscus.minimize.line_search)."""
