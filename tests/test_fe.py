"""Closed-form checks of the beam finite elements (flexdae.fem.beam).

The beam is the paper's connecting rod (Shin & Yoo, numerical example):
L = 0.3048 m, solid circle d = 6.35e-3 m, E = 2.0e11 Pa, mass 7.562e-2 kg.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
import scipy.linalg as sla

from flexdae.errors import InputError, MeshError
from flexdae.fem.beam import Beam, Material, Section, condensation_basis, parse_dof
from flexdae.modes.sets import mode_set, normal_modes, reference_dofs

L = 0.3048  # [m]
D = 6.35e-3  # [m]
E = 2.0e11  # [Pa]
MASS = 7.562e-2  # [kg]
SECTION = Section.circle(D)
RHO = MASS / (L * SECTION.area)  # [kg/m^3], about 7834
MATERIAL = Material(E, RHO)
EI = E * SECTION.second_moment
RHO_A = RHO * SECTION.area


def rod(elements: int = 4, mass: str = "lumped") -> Beam:
    return Beam(L, elements, SECTION, MATERIAL, mass=mass)


def free_dofs(beam: Beam) -> np.ndarray:
    """Simply supported: node 1 x, y and the last node y held."""
    return np.setdiff1d(np.arange(beam.ndof), reference_dofs(beam, "simply-supported"))


def ss_point_load(x: np.ndarray, a: float, P: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Deflection and slope of a simply supported beam, load P at x = a.

    Gere & Timoshenko, Mechanics of Materials, App. G, case 5 (also Roark,
    table 8.1 case 1e), in the load direction, b = L - a:
        v(x)  = P b x (L^2 - b^2 - x^2) / (6 E I L)            for x <= a
        v'(x) = P b (L^2 - b^2 - 3 x^2) / (6 E I L)
    and, by mirror symmetry (x -> L - x, a <-> b), for x >= a:
        v(x)  = P a (L - x) (L^2 - a^2 - (L - x)^2) / (6 E I L)
        v'(x) = -P a (L^2 - a^2 - 3 (L - x)^2) / (6 E I L)
    """
    b = L - a
    xm = L - x
    left = x <= a
    v = np.where(
        left,
        P * b * x * (L**2 - b**2 - x**2),
        P * a * xm * (L**2 - a**2 - xm**2),
    ) / (6 * EI * L)
    slope = np.where(
        left,
        P * b * (L**2 - b**2 - 3 * x**2),
        -P * a * (L**2 - a**2 - 3 * xm**2),
    ) / (6 * EI * L)
    return v, slope


# ---------------------------------------------------------------------------
# Section and matrices
# ---------------------------------------------------------------------------
def test_circle_section_area_and_second_moment():
    """Solid circle: A = pi d^2 / 4, I = pi d^4 / 64, outer fibre at d / 2."""
    assert SECTION.area == pytest.approx(np.pi * D**2 / 4, rel=1e-15)
    assert SECTION.second_moment == pytest.approx(np.pi * D**4 / 64, rel=1e-15)
    assert SECTION.depth == pytest.approx(D / 2, rel=1e-15)
    # the paper's rod: density of steel, about 7834 kg/m^3
    assert RHO == pytest.approx(7834.0, rel=1e-3)


def test_consistent_mass_element_is_textbook_matrix():
    """Gauss-point consistent mass equals the closed-form element mass.

    Przemieniecki (1968) eq. 11.32 / Cook et al., Concepts and Applications of
    FEA, eq. 11.3-5: bending rho A L / 420 [[156, 22L, 54, -13L], ...], axial
    rho A L / 6 [[2, 1], [1, 2]].
    """
    b = Beam(L, 1, SECTION, MATERIAL, mass="consistent")
    M = b.mass_matrix()
    h = L
    mb = (
        RHO_A
        * h
        / 420
        * np.array(
            [
                [156, 22 * h, 54, -13 * h],
                [22 * h, 4 * h**2, 13 * h, -3 * h**2],
                [54, 13 * h, 156, -22 * h],
                [-13 * h, -3 * h**2, -22 * h, 4 * h**2],
            ]
        )
    )
    ma = RHO_A * h / 6 * np.array([[2.0, 1.0], [1.0, 2.0]])
    bend, ax = [1, 2, 4, 5], [0, 3]
    np.testing.assert_allclose(M[np.ix_(bend, bend)], mb, rtol=0, atol=1e-14 * np.abs(mb).max())
    np.testing.assert_allclose(M[np.ix_(ax, ax)], ma, rtol=1e-14)
    assert np.abs(M[np.ix_(ax, bend)]).max() == 0.0  # axial and bending uncoupled


def test_lumped_mass_is_trapezoid_on_translations():
    """Lumped mass (the paper): rho A h at interior nodes, half at the ends,
    rotations massless; the diagonal sums to the rod mass 7.562e-2 kg."""
    b = rod(4, "lumped")
    M = b.mass_matrix()
    h = L / 4
    expected = RHO_A * h * np.array([0.5, 1, 1, 1, 0.5])
    np.testing.assert_allclose(np.diag(M)[0::3], expected, rtol=1e-14)
    np.testing.assert_allclose(np.diag(M)[1::3], expected, rtol=1e-14)
    assert np.abs(M[2::3]).max() == 0.0
    assert np.count_nonzero(M - np.diag(np.diag(M))) == 0
    assert np.diag(M)[1::3].sum() == pytest.approx(MASS, rel=1e-14)


@pytest.mark.parametrize("mass", ["lumped", "consistent"])
def test_rigid_translation_carries_total_mass_and_no_strain(mass):
    """r^T M r = m for a rigid translation (7.562e-2 kg) and K r = 0 for the
    three planar rigid motions (x, y, rotation v = x, r = 1), which the
    linear/Hermite shape functions reproduce exactly."""
    b = rod(4, mass)
    M, K = b.mass_matrix(), b.stiffness()
    rx, ry, rot = np.zeros(b.ndof), np.zeros(b.ndof), np.zeros(b.ndof)
    rx[0::3] = 1.0
    ry[1::3] = 1.0
    rot[1::3], rot[2::3] = b.x, 1.0
    assert rx @ M @ rx == pytest.approx(MASS, rel=1e-13)
    assert ry @ M @ ry == pytest.approx(MASS, rel=1e-13)
    scale = np.abs(K).max()
    for r in (rx, ry, rot):
        assert np.abs(K @ r).max() < 1e-12 * scale


# ---------------------------------------------------------------------------
# Static deflection: cubic elements are nodally exact for nodal loads
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("elements", [4, 8])
@pytest.mark.parametrize("where", [0.25, 0.5])
def test_simply_supported_point_load_nodally_exact(elements, where):
    """K^-1 f at every node equals the Gere/Roark closed form to 1e-10
    (deflection and slope), load 1 N at the quarter point or mid-span.

    Hermite cubics contain the exact solution between loaded nodes (it is
    cubic there), so the FE solution is exact at the nodes."""
    b = rod(elements, "lumped")
    free = free_dofs(b)
    a = where * L
    node = round(where * elements) + 1
    f = np.zeros(b.ndof)
    f[b.dof(f"{node}y")] = 1.0
    u = np.zeros(b.ndof)
    K = b.stiffness()
    u[free] = np.linalg.solve(K[np.ix_(free, free)], f[free])
    v, slope = ss_point_load(b.x, a)
    np.testing.assert_allclose(u[1::3], v, rtol=0, atol=1e-10 * np.abs(v).max())
    np.testing.assert_allclose(u[2::3], slope, rtol=0, atol=1e-10 * np.abs(slope).max())
    assert np.abs(u[0::3]).max() < 1e-10 * np.abs(v).max()  # no axial response
    if where == 0.5:
        # textbook mid-span value P L^3 / (48 E I) = 3.6958e-5 m per newton
        assert u[b.dof(f"{node}y")] == pytest.approx(L**3 / (48 * EI), rel=1e-10)


# ---------------------------------------------------------------------------
# Exact static condensation of massless rotations (lumped mass)
# ---------------------------------------------------------------------------
def test_condensation_reproduces_full_singular_pencil_frequencies():
    """Frequencies of T^T K T, T^T M T equal the finite eigenvalues of the full
    singular-mass pencil (K, M) (scipy.linalg.eig, QZ), 4 lumped elements:
    7 finite eigenvalues (the 7 free translations), 5 infinite (rotations)."""
    b = rod(4, "lumped")
    free = free_dofs(b)
    K = b.stiffness()[np.ix_(free, free)]
    M = b.mass_matrix()[np.ix_(free, free)]
    lam = sla.eig(K, M, right=False)
    finite = np.isfinite(lam)
    assert finite.sum() == 7
    w_full = np.sort(np.sqrt(lam[finite].real))
    T = condensation_basis(K, M)
    assert T.shape == (12, 7)
    w_cond = np.sqrt(sla.eigh(T.T @ K @ T, T.T @ M @ T, eigvals_only=True))
    np.testing.assert_allclose(w_cond, w_full, rtol=1e-10)
    _, w_modes = normal_modes(b, reference_dofs(b, "simply-supported"), 7)
    np.testing.assert_allclose(w_modes, w_full, rtol=1e-10)
    # and the Nodal mode set (coordinates: the 7 translations) has them too
    np.testing.assert_allclose(mode_set(b, "Nodal").frequencies, w_full, rtol=1e-10)


@pytest.mark.parametrize("node", [2, 3, 4])
def test_condensation_reproduces_static_deflection(node):
    """u = T (T^T K T)^-1 T^T f equals K^-1 f to 1e-10 for a force on a
    translation (no moment on the massless rotations: the condition under
    which condensation is exact)."""
    b = rod(4, "lumped")
    free = free_dofs(b)
    K = b.stiffness()[np.ix_(free, free)]
    M = b.mass_matrix()[np.ix_(free, free)]
    T = condensation_basis(K, M)
    f = np.zeros(b.ndof)
    f[b.dof(f"{node}y")] = 1.0
    f[b.dof(f"{node}x")] = 0.5
    f = f[free]
    u_full = np.linalg.solve(K, f)
    u_cond = T @ np.linalg.solve(T.T @ K @ T, T.T @ f)
    np.testing.assert_allclose(u_cond, u_full, rtol=0, atol=1e-10 * np.abs(u_full).max())


def test_condensation_is_identity_without_massless_dofs():
    """Consistent mass has no massless DOF: T = I (nothing condensed)."""
    b = rod(4, "consistent")
    free = free_dofs(b)
    T = condensation_basis(b.stiffness()[np.ix_(free, free)], b.mass_matrix()[np.ix_(free, free)])
    np.testing.assert_array_equal(T, np.eye(free.size))


# ---------------------------------------------------------------------------
# DOF names and errors
# ---------------------------------------------------------------------------
def test_parse_dof_names():
    """Index 3 (node - 1) + component, x=0, y=1, r=2 (fe module docstring)."""
    assert parse_dof("3y", 5) == 7
    assert parse_dof("5x", 5) == 12
    assert parse_dof("2r", 5) == 5
    assert parse_dof((4, "v"), 5) == 10
    assert parse_dof(14, 5) == 14


@pytest.mark.parametrize(
    ("make", "error", "message"),
    [
        (lambda: Beam(-0.3, 4, SECTION, MATERIAL), InputError, "length must be positive, got -0.3"),
        (lambda: Beam(0.0, 4, SECTION, MATERIAL), InputError, "length must be positive, got 0.0"),
        (lambda: Material(0.0, RHO), InputError, "youngs_modulus must be positive, got 0.0"),
        (lambda: Material(-2e11, RHO), InputError, "youngs_modulus must be positive, got -2"),
        (lambda: Material(E, -1.0), InputError, "density must be positive, got -1.0"),
        (lambda: Material(E, float("nan")), InputError, "density must be finite, got nan"),
        (lambda: Section.circle(-1e-3), InputError, "diameter must be positive, got -0.001"),
        (lambda: Section.circle(0), InputError, "diameter must be positive, got 0"),
        (lambda: Beam(L, 0, SECTION, MATERIAL), InputError, "elements must be >= 1, got 0"),
        (
            lambda: Beam(L, 4.5, SECTION, MATERIAL),
            InputError,
            "elements must be an integer, got 4.5",
        ),
        (
            lambda: Beam(L, "4", SECTION, MATERIAL),
            InputError,
            "elements must be an integer, got '4'",
        ),
        (lambda: Beam(L, 4, SECTION, MATERIAL, mass="diag"), InputError, "mass must be"),
        (lambda: rod(4).dof("9y"), MeshError, "DOF '9y': node 9 does not exist (nodes 1..5)"),
        (lambda: rod(4).dof("3q"), MeshError, "DOF '3q' does not parse"),
        (lambda: rod(4).dof(15), MeshError, "DOF index 15 does not exist"),
    ],
)
def test_bad_input_raises_naming_parameter_and_value(make, error, message):
    """Errors are flexdae errors whose message quotes the parameter and value
    (STYLE.md, convention 5)."""
    with pytest.raises(error, match=re.escape(message)):
        make()
