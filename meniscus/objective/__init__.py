"""The per-particle objective that each time step minimises (paper Eq. 8), as its four terms:

    inertia   meniscus.objective.inertia    m/(2 dt^2) |x - x*|^2
    bulk      meniscus.objective.bulk       V0 f(rho), rho from the fluid's pairs and the solid's Phi
    cohesion  meniscus.objective.cohesion   K_f/2 V0^2 sum_ij Psi(|x_i - x_j|)
    adhesion  meniscus.objective.adhesion   V0 sum_T K_T Phi_Psi,T(x_i)

added in one place (meniscus.objective.total). `Objective` (meniscus.objective.evaluate)
evaluates them for the descent (meniscus.minimize): the energy and the per-particle fields at a
set of positions, and the gradient with its diagonal preconditioner. The pair sums run over the
neighbour lists (meniscus.objective.pair_sums, or the CPU's loops: meniscus.backend); the solids'
terms come from their exact integrals (meniscus.boundary) or a first-order model of them
(meniscus.objective.solid_terms).
"""
