"""The terms of the objective (paper Eq. 8), one module each.

Each term provides its per-particle value and the derivatives that the descent in
`meniscus.solver` combines into the gradient of the total energy.
"""
