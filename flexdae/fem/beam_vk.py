"""The von Karman beam element: the energy beyond the linear one and its derivatives.

Moderate rotations, membrane strain u' + v'^2 / 2 (``flexdae.modes.stiffening``
explains the theory and its use on mode sets). Plain loops: compiled by numba
with the equations of a scene that has a von Karman body
(``flexdae.dae.compiled``), plain Python otherwise.
"""

from __future__ import annotations

import numpy as np

from flexdae.fem.loops import matvec


def vk_element(de, pointwise, eale, bu, bv, gw):
    """Von Karman energy beyond the linear one of one element and its gradient.

    E_e = EA Le sum_g W_g (u' h + h^2 / 2) with h = v'^2 / 2 at each Gauss point
    (``pointwise``) or h its element mean sum_g W_g v'_g^2 / 2 (default: reduced
    integration of the membrane strain, no membrane locking; ``modes.stiffening``).

    Parameters
    ----------
    de : (6,) element DOFs u, v, r of both nodes

    Returns
    -------
    energy [J], f (6,) d energy / d de [N, N m]
    """
    ng = gw.size
    f = np.zeros(6)
    a = matvec(bu, de)  # u' at the Gauss points (constant in the element)
    c = matvec(bv, de)  # v'
    if pointwise:
        energy = 0.0
        for g in range(ng):
            wg = eale * gw[g]
            h = 0.5 * c[g] * c[g]
            energy += wg * (a[g] * h + 0.5 * h * h)
            for j in range(6):
                f[j] += wg * (h * bu[g, j] + (a[g] + h) * c[g] * bv[g, j])
        return energy, f
    hb = 0.0
    ab = 0.0
    for g in range(ng):
        hb += gw[g] * 0.5 * c[g] * c[g]
        ab += gw[g] * a[g]
    for j in range(6):
        abd = 0.0
        mj = 0.0
        for g in range(ng):
            abd += gw[g] * bu[g, j]
            mj += gw[g] * c[g] * bv[g, j]
        f[j] = eale * (hb * abd + (ab + hb) * mj)
    return eale * (ab * hb + 0.5 * hb * hb), f


def vk_element_tangent(de, pointwise, eale, bu, bv, gw):
    """d f / d de of ``vk_element``, (6, 6), symmetric."""
    ng = gw.size
    k = np.zeros((6, 6))
    a = matvec(bu, de)
    c = matvec(bv, de)
    if pointwise:
        for g in range(ng):
            wg = eale * gw[g]
            h = 0.5 * c[g] * c[g]
            for i in range(6):
                for j in range(6):
                    k[i, j] += wg * (
                        c[g] * (bu[g, i] * bv[g, j] + bv[g, i] * bu[g, j])
                        + (a[g] + 3 * h) * bv[g, i] * bv[g, j]
                    )
        return k
    hb = 0.0
    ab = 0.0
    abd = np.zeros(6)
    mv = np.zeros(6)
    for g in range(ng):
        hb += gw[g] * 0.5 * c[g] * c[g]
        ab += gw[g] * a[g]
        for j in range(6):
            abd[j] += gw[g] * bu[g, j]
            mv[j] += gw[g] * c[g] * bv[g, j]
    for i in range(6):
        for j in range(6):
            bvv = 0.0
            for g in range(ng):
                bvv += gw[g] * bv[g, i] * bv[g, j]
            k[i, j] = eale * (abd[i] * mv[j] + mv[i] * abd[j] + mv[i] * mv[j] + (ab + hb) * bvv)
    return k
