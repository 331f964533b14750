"""Surface energy: cohesion and adhesion from one squared-colour-gradient functional.

With g_i = grad c_f(i) = sum_j V grad W_ij (the fluid's colour gradient, paper Eq. 4 first term,
He et al. 2015) and s_i = grad c_s(i) = grad Phi_i = -N_i (the solid's, from its triangles), the
squared gradient of the total composition c_f + c_s is |g|^2 + 2 g.s + |s|^2. Per particle we keep

    e_i = V0 [ K_f/2 |g_i|^2 + g_i . sum_T K_T s_T ] = V0 [ K_f/2 |g_i|^2 - g_i . q_i ],

q_i = sum_T K_T N_T over the triangles T of solids with adhesion K_T. The cross term is negative
where liquid touches a solid (g points away from the wall, s into it), so contact lowers the
energy: adhesion, zero when K_T = 0 and stronger as K_T grows. The |s|^2 term is dropped: it
depends on the distance to the wall alone and would repel (docs/method.md).

Gradient of the total energy (u_i = K_f g_i - q_i, H the Hessian of W):
    dE/dx_k = V0 V sum_j H(x_k - x_j) (u_k - u_j) - V0 J_k^T g_k,   J_k = dq_k/dx_k.
"""

import warp as wp

from meniscus.kernels import kernel_hessian_times


@wp.func
def surface_energy(g: wp.vec3, q: wp.vec3, cohesion: float, volume: float) -> float:
    return volume * (0.5 * cohesion * wp.dot(g, g) - wp.dot(g, q))


@wp.func
def surface_pair_gradient(d: wp.vec3, u_i: wp.vec3, u_j: wp.vec3, h: float) -> wp.vec3:
    """H(x_i - x_j) (u_i - u_j): the pair part of dE/dx_i, before the factor V0 V."""
    return kernel_hessian_times(d, u_i - u_j, h)


@wp.func
def surface_solid_gradient(g: wp.vec3, j: wp.mat33, volume: float) -> wp.vec3:
    """-V0 J^T g: how the solid's colour gradient moves with the particle itself."""
    return -volume * (wp.transpose(j) @ g)
