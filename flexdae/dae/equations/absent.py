"""What the compiled equations of a scene use in place of the parts it does not have.

A scene without springs, torsional springs, beam energies, one of the two
beam theories, or coordinates without inertia compiles these stand-ins
instead of those parts' kernels (``flexdae.dae.compiled``): the same
signatures and result types, for counts that are zero in that scene, so the
loops that would call the real kernels never run and numba never compiles
them. ``PARTS`` says which stand-ins replace which part; the plain-Python
equations never use this module.
"""

from __future__ import annotations

import numpy as np

_EQ = "flexdae/dae/equations/"
# part -> (the source files it owns, which the stand-ins replace; the stand-ins)
PARTS = {
    "springs": (
        (_EQ + "springs.py",),
        ("spring_forces", "add_spring_jacobians", "spring_potential", "spring_damping_power"),
    ),
    "torsion": (
        (_EQ + "torsion.py",),
        (
            "add_torsion_forces",
            "add_torsion_jacobians",
            "torsion_potential",
            "torsion_damping_power",
        ),
    ),
    "beams": (
        (
            "flexdae/fem/beam_vk.py",
            "flexdae/fem/beam_exact.py",
            "flexdae/fem/beam_energy.py",
            _EQ + "beams.py",
        ),
        ("add_nl_forces", "add_nl_tangents", "nl_energy", "nl_tangent", "nl_rate"),
    ),
    "von_karman": (("flexdae/fem/beam_vk.py",), ("vk_element", "vk_element_tangent")),
    "exact": (("flexdae/fem/beam_exact.py",), ("cr_element",)),
    "massless": ((_EQ + "massless.py",), ("massless_rows",)),
}


# -- springs --------------------------------------------------------------------------
def spring_forces(I, R, Z, r, rv):
    return np.zeros(r.size, dtype=np.complex128), np.zeros(0)


def add_spring_jacobians(Hx, Hv, I, R, Z, nq, v, e, sp, ev, r, rv):
    return None


def spring_potential(I, R, Z, r):
    return 0.0


def spring_damping_power(I, R, Z, r, rv):
    return 0.0


# -- torsional springs ------------------------------------------------------------------
def add_torsion_forces(g, I, R, q, v):
    return None


def add_torsion_jacobians(Hx, Hv, I, R):
    return None


def torsion_potential(I, R, q):
    return 0.0


def torsion_damping_power(I, R, v):
    return 0.0


# -- beam energies ------------------------------------------------------------------------
def add_nl_forces(F, I, R, q):
    return None


def add_nl_tangents(Jx, I, R, q):
    return None


def nl_energy(I, R, q):
    return 0.0


def nl_tangent(I, R, i, qf):
    return np.zeros((qf.size, qf.size))


def nl_rate(I, R, i, qf, vf, derivative):
    return np.zeros(qf.size), np.zeros((qf.size, qf.size))


def vk_element(de, pointwise, eale, bu, bv, gw):
    return 0.0, np.zeros(6)


def vk_element_tangent(de, pointwise, eale, bu, bv, gw):
    return np.zeros((6, 6))


def cr_element(de, le, ke, tangent):
    return 0.0, np.zeros(6), np.zeros((0, 0))


# -- coordinates without inertia ---------------------------------------------------------
def massless_rows(I, R, q, v, out, derivative, Sq, Sv):
    return None
