"""The geometrically exact (co-rotational) beam element.

Crisfield 1991, vol. 1, sec. 7.2-7.4; Battini & Pacoste 2002. Plain loops:
compiled by numba with the equations of a scene that has an exact body
(``flexdae.dae.compiled``), plain Python otherwise.
"""

from __future__ import annotations

import numpy as np

from flexdae.fem.loops import matvec


def cr_local(de, le):
    """Chord and local deformations of a co-rotational element.

    de (6,): u, v, r of both nodes in the body frame, the element lying from
    (x1, 0) to (x1 + le, 0) undeformed. Returns the chord length l, its
    direction cos, sin (c, s), the elongation ul = l - le (as (l^2 - le^2) /
    (l + le), free of cancellation at small strain) and the sections' rotations
    relative to the chord t1, t2 (wrapped to (-pi, pi]: a node may turn any
    number of times, its element's bending stays below half a turn)."""
    du = de[3] - de[0]
    dy = de[4] - de[1]
    dx = le + du
    ln = np.sqrt(dx * dx + dy * dy)
    c = dx / ln
    s = dy / ln
    ul = ((2 * le + du) * du + dy * dy) / (ln + le)
    t1 = np.arctan2(np.sin(de[2]) * c - np.cos(de[2]) * s, np.cos(de[2]) * c + np.sin(de[2]) * s)
    t2 = np.arctan2(np.sin(de[5]) * c - np.cos(de[5]) * s, np.cos(de[5]) * c + np.sin(de[5]) * s)
    return ln, c, s, ul, t1, t2


def cr_element(de, le, ke, tangent):
    """Geometrically exact energy beyond the linear one of one element, its gradient and
    its Hessian.

    Co-rotational Euler-Bernoulli element (Crisfield, *Non-linear Finite Element
    Analysis of Solids and Structures*, vol. 1, 1991, sec. 7.2-7.4; Battini &
    Pacoste 2002): the element's rigid motion is removed exactly by its chord,
    and a shallow-arch element acts on what is left: with the section rotations
    t1, t2 relative to the chord and the local cubic deflection they define, the
    membrane strain is the element mean

        eps = ul / le + (2 t1^2 - t1 t2 + 2 t2^2) / 30      (= ul/le + mean w'^2/2)
        U = EA le eps^2 / 2 + EI/le (2 t1^2 + 2 t1 t2 + 2 t2^2),

    valid for displacements and rotations of any size with small strains; the
    t^2 term carries the axial force's stiffening of bending inside the element
    (without it, the plain linear local element, the slider-crank's rod on 8
    elements was 2.0 % off a converged solution instead of 0.x %; measured
    2026-12-16) and is the element mean, which does not lock. With the local
    forces N = EA eps, M1 = dU/dt1, M2 = dU/dt2, r = dl/dde = (-c, -s, 0, c, s, 0)
    and z = (s, -c, 0, -s, c, 0) (l dbeta/dde), b_k = e_{3k} - z / l (dt_k/dde):

        f = N r + M1 b1 + M2 b2
        K = B^T k_l B + N z z^T / l + (M1 + M2) (r z^T + z r^T) / l^2

    k_l the local Hessian in (ul, t1, t2). ke is the linear element's stiffness
    (EA/le = ke[0, 0], 4 EI/le = ke[2, 2], 2 EI/le = ke[2, 5]); returned are U -
    de.ke.de/2, f - ke de and K - ke (the linear part is the body's K). Returns
    energy, f (6,), K (6, 6) (with ``tangent``; else K is empty (0, 0): the residual
    needs no Hessian, and skipping it halves the element's cost)."""
    ka, kb, kc = ke[0, 0], ke[2, 2], ke[2, 5]
    ln, c, s, ul, t1, t2 = cr_local(de, le)
    ea_le = ka * le * le  # EA le
    g1 = (4 * t1 - t2) / 30  # d eps / d t1
    g2 = (4 * t2 - t1) / 30
    eps = ul / le + (2 * t1 * t1 - t1 * t2 + 2 * t2 * t2) / 30
    N = ka * le * eps  # EA eps
    M1 = kb * t1 + kc * t2 + N * le * g1
    M2 = kc * t1 + kb * t2 + N * le * g2
    r = np.array([-c, -s, 0.0, c, s, 0.0])
    z = np.array([s, -c, 0.0, -s, c, 0.0])
    B = np.empty((3, 6))
    for j in range(6):
        B[0, j] = r[j]
        B[1, j] = -z[j] / ln
        B[2, j] = -z[j] / ln
    B[1, 2] += 1.0
    B[2, 5] += 1.0
    kde = matvec(ke, de)
    energy = 0.5 * ea_le * eps * eps + 0.5 * kb * (t1 * t1 + t2 * t2) + kc * t1 * t2
    for j in range(6):
        energy -= 0.5 * de[j] * kde[j]
    f = N * B[0] + M1 * B[1] + M2 * B[2] - kde
    if not tangent:
        return energy, f, np.empty((0, 0))
    # local Hessian in (ul, t1, t2)
    kl = np.empty((3, 3))
    kl[0, 0] = ka
    kl[0, 1] = kl[1, 0] = ka * le * g1
    kl[0, 2] = kl[2, 0] = ka * le * g2
    kl[1, 1] = kb + ea_le * g1 * g1 + N * le * 4 / 30
    kl[2, 2] = kb + ea_le * g2 * g2 + N * le * 4 / 30
    kl[1, 2] = kl[2, 1] = kc + ea_le * g1 * g2 - N * le / 30
    KB = kl @ B
    K = np.empty((6, 6))
    g = (M1 + M2) / (ln * ln)
    for i in range(6):
        for j in range(6):
            acc = 0.0
            for a in range(3):
                acc += B[a, i] * KB[a, j]
            K[i, j] = acc + N * z[i] * z[j] / ln + g * (r[i] * z[j] + z[i] * r[j]) - ke[i, j]
    return energy, f, K
