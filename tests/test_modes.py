"""Checks of the deformation mode sets (flexdae.modes.sets) against closed forms
and against the defining properties of each mode kind (Craig 1981).

The beam is the paper's connecting rod (Shin & Yoo, numerical example):
L = 0.3048 m, solid circle d = 6.35e-3 m, E = 2.0e11 Pa, mass 7.562e-2 kg,
simply supported (node 1 x, y and the last node y held) unless stated.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
import scipy.linalg as sla

from flexdae.errors import FlexdaeError, MeshError, ModeSetError
from flexdae.fem.beam import Beam, Material, Section
from flexdae.modes.sets import (
    attachment_mode,
    constraint_mode,
    craig_bampton,
    mode_set,
    normal_modes,
    parse_set,
    reference_dofs,
    residual_attachment_mode,
)

L = 0.3048  # [m]
D = 6.35e-3  # [m]
E = 2.0e11  # [Pa]
MASS = 7.562e-2  # [kg]
SECTION = Section.circle(D)
RHO = MASS / (L * SECTION.area)  # [kg/m^3]
MATERIAL = Material(E, RHO)
EI = E * SECTION.second_moment
RHO_A = RHO * SECTION.area
SS = "simply-supported"
MASSES = ["lumped", "consistent"]


def rod(elements: int = 4, mass: str = "lumped") -> Beam:
    return Beam(L, elements, SECTION, MATERIAL, mass=mass)


def exact_ss_frequencies(n: int) -> np.ndarray:
    """Euler-Bernoulli simply supported beam: w_n = (n pi / L)^2 sqrt(EI / (rho A))
    [rad/s] (Craig 1981, eq. 11.43; Blevins, Formulas for Natural Frequency,
    table 8-1). For the rod: 852.131, 3408.524, 7669.179 rad/s."""
    k = np.arange(1, n + 1) * np.pi / L
    return k**2 * np.sqrt(EI / RHO_A)


def ss_modes(beam: Beam, n: int = 3):
    return normal_modes(beam, reference_dofs(beam, SS), n)


def free_problem(beam: Beam):
    """Free DOFs and K, M restricted to them (simply supported)."""
    free = np.setdiff1d(np.arange(beam.ndof), reference_dofs(beam, SS))
    K, M = beam.stiffness(), beam.mass_matrix()
    return free, K[np.ix_(free, free)], M[np.ix_(free, free)]


def projector(Psi: np.ndarray) -> np.ndarray:
    """Orthogonal projector onto the column space of Psi."""
    Q = sla.orth(Psi)
    return Q @ Q.T


# ---------------------------------------------------------------------------
# Normal modes: frequencies, regression numbers, convergence
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("mass", MASSES)
def test_simply_supported_frequencies_32_elements(mass):
    """First three frequencies within 0.1 % of the closed form (852.1, 3408.5,
    7669.2 rad/s); measured errors at 32 elements are below 6e-6 for both."""
    _, w = ss_modes(rod(32, mass))
    np.testing.assert_allclose(w, exact_ss_frequencies(3), rtol=1e-3)


def test_four_element_frequencies_regression():
    """Measured 4-element frequencies [rad/s] (regression values, 1e-6):

    lumped:     851.8710244351, 3383.7808253465, 7184.5005380785
    consistent: 852.3522617119, 3421.9770746346, 7809.3142164490

    Lumped is below and consistent above the exact 852.131, 3408.524,
    7669.179 rad/s (the consistent mass gives a Rayleigh-Ritz upper bound).
    """
    _, wl = ss_modes(rod(4, "lumped"))
    _, wc = ss_modes(rod(4, "consistent"))
    np.testing.assert_allclose(wl, [851.8710244351, 3383.7808253465, 7184.5005380785], rtol=1e-6)
    np.testing.assert_allclose(wc, [852.3522617119, 3421.9770746346, 7809.3142164490], rtol=1e-6)
    exact = exact_ss_frequencies(3)
    assert np.all(wl < exact)
    assert np.all(wc > exact)


@pytest.mark.parametrize("elements", [4, 7])
def test_lumped_frequencies_match_discrete_closed_form(elements):
    """Lumped mass, rotations condensed exactly: the discrete frequencies are

        w_n^2 = (EI / (rho A)) 12 (1 - cos t)^2 / (h^4 (2 + cos t)),  t = n pi h / L,

    with the nodal modes exactly sin(n pi x_j / L).

    Derivation: condensed Hermite cubics are nodally exact, so nodal
    deflections under nodal loads form a cubic spline whose third-derivative
    jumps are the loads / EI; the uniform-spline relations (Ahlberg, Nilson &
    Walsh 1967, ch. 2: M_{j-1} + 4 M_j + M_{j+1} = 6 d^2 y_j / h^2 and
    jump_j = d^2 M_j / h) applied to y_j = sin(n pi x_j / L) give the formula.
    Its expansion w_h / w = 1 - t^4 / 1440 + ... shows the error is O(h^4).
    """
    b = rod(elements, "lumped")
    Phi, w = ss_modes(b)
    h = L / elements
    t = np.arange(1, 4) * np.pi * h / L
    w_closed = np.sqrt(EI / RHO_A * 12 * (1 - np.cos(t)) ** 2 / (h**4 * (2 + np.cos(t))))
    np.testing.assert_allclose(w, w_closed, rtol=1e-10)
    for n in range(3):
        shape = np.sin((n + 1) * np.pi * b.x / L)
        v = Phi[1::3, n]
        np.testing.assert_allclose(v * (shape @ shape) / (v @ shape), shape, rtol=0, atol=1e-10)


def test_consistent_frequencies_match_bloch_dispersion():
    """Consistent mass, 4 elements: each frequency is the acoustic branch of
    the periodic (Bloch) problem of one Hermite element, textbook matrices
    (Przemieniecki 1968: k = EI/h^3 [[12, 6h, -12, 6h], ...],
    m = rho A h / 420 [[156, 22h, 54, -13h], ...]) at wavenumber t = n pi h / L:
    det(K(t) - w^2 M(t)) = 0 with X(t) = X_aa + X_bb + X_ab e^{it} + X_ba e^{-it}.
    An odd extension of the simply supported beam is periodic, so its modes
    are y_j = sin(n pi x_j / L), r_j ~ cos(n pi x_j / L). Independent of
    flexdae's Gauss-point mass assembly."""
    elements = 4
    h = L / elements
    k = (
        EI
        / h**3
        * np.array(
            [
                [12, 6 * h, -12, 6 * h],
                [6 * h, 4 * h**2, -6 * h, 2 * h**2],
                [-12, -6 * h, 12, -6 * h],
                [6 * h, 2 * h**2, -6 * h, 4 * h**2],
            ]
        )
    )
    m = (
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

    def bloch(x, t):
        a, b = slice(0, 2), slice(2, 4)
        return x[a, a] + x[b, b] + x[a, b] * np.exp(1j * t) + x[b, a] * np.exp(-1j * t)

    w_bloch = [
        np.sqrt(sla.eigh(bloch(k, t), bloch(m, t), eigvals_only=True)[0])
        for t in np.arange(1, 4) * np.pi * h / L
    ]
    _, w = ss_modes(rod(elements, "consistent"))
    np.testing.assert_allclose(w, w_bloch, rtol=1e-10)


@pytest.mark.parametrize("mass", MASSES)
def test_frequency_convergence_rate(mass):
    """Slope of log(relative error) vs log(h) over 8, 16, 32 elements is 4
    within 0.3 for each of the first three modes.

    Consistent Hermite mass: O(h^4) frequency error, the classic result
    (Strang & Fix 1973, sec. 6.3: eigenvalue error O(h^{2(k+1-m)}), k = 3, m = 2).
    Lumped mass with exact condensation of the rotations: also O(h^4), not
    O(h^2), see test_lumped_frequencies_match_discrete_closed_form
    (w_h / w = 1 - (n pi h / L)^4 / 1440 + ...).
    Measured slopes, modes 1..3: lumped 4.03, 4.10, 4.21; consistent 4.00,
    3.99, 3.97. Over 4..32 elements lumped gives 4.07, 4.25, 4.49: mode 3 on
    4 elements is pre-asymptotic, hence 8 as the coarsest mesh.
    """
    n_el = np.array([8, 16, 32])
    errors = np.array(
        [np.abs(ss_modes(rod(n, mass))[1] / exact_ss_frequencies(3) - 1) for n in n_el]
    )
    h = L / n_el
    slopes = [np.polyfit(np.log(h), np.log(errors[:, j]), 1)[0] for j in range(3)]
    np.testing.assert_allclose(slopes, 4.0, atol=0.3)


# ---------------------------------------------------------------------------
# Orthogonality and the defining properties of each mode kind
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("mass", MASSES)
def test_normal_modes_mass_normalised(mass):
    """Phi^T M Phi = I and Phi^T K Phi = diag(w^2) on the full DOFs (M from
    beam.mass_matrix()); held DOFs are zero."""
    b = rod(4, mass)
    Phi, w = ss_modes(b, 5)
    np.testing.assert_allclose(Phi.T @ b.mass_matrix() @ Phi, np.eye(5), atol=1e-12)
    Kr = Phi.T @ b.stiffness() @ Phi
    np.testing.assert_allclose(Kr, np.diag(w**2), rtol=0, atol=1e-10 * w[-1] ** 2)
    assert np.all(Phi[list(reference_dofs(b, SS))] == 0.0)


@pytest.mark.parametrize("mass", MASSES)
def test_residual_attachment_modes(mass):
    """Residual attachment mode (Craig eq. 19.38) equals K^-1 e - Phi W^-2 Phi^T e
    (computed here with numpy on the free DOFs) and is M- and K-orthogonal to
    the kept normal modes (because Phi^T M K^-1 = W^-2 Phi^T and
    Phi^T K K^-1 = Phi^T). 6 elements, so that 2N2A is independent for lumped
    mass too (5 transverse DOFs with mass). Tolerances are relative to the
    terms that cancel: Phi^T M K^-1 e and Phi^T e."""
    b = rod(6, mass)
    free, K, _ = free_problem(b)
    Phi, w = ss_modes(b, 2)
    M_full, K_full = b.mass_matrix(), b.stiffness()
    ms = mode_set(b, "2N2A", attach_dofs=("2y", "4y"))
    assert ms.labels == ("N1", "N2", "RA(2y)", "RA(4y)")
    for col, name in zip((2, 3), ("2y", "4y")):
        e = np.zeros(b.ndof)
        e[b.dof(name)] = 1.0
        static = np.zeros(b.ndof)
        static[free] = np.linalg.solve(K, e[free])
        expected = static - Phi @ ((Phi.T @ e) / w**2)
        psi = ms.Psi[:, col]
        np.testing.assert_allclose(psi, expected, rtol=0, atol=1e-12 * np.abs(static).max())
        np.testing.assert_allclose(
            residual_attachment_mode(b, reference_dofs(b, SS), name, Phi, w),
            expected,
            rtol=0,
            atol=1e-12 * np.abs(static).max(),
        )
        assert np.abs(Phi.T @ M_full @ psi).max() < 1e-10 * np.abs(Phi.T @ M_full @ static).max()
        assert np.abs(Phi.T @ K_full @ psi).max() < 1e-10 * np.abs(Phi.T @ e).max()


@pytest.mark.parametrize("mass", MASSES)
def test_residual_constraint_modes_mass_orthogonal(mass):
    """Residual constraint modes are M-orthogonal to the kept normal modes and
    keep the unit displacement's span: span{Phi, RC} = span{Phi, C}
    (6 elements; tolerance relative to Phi^T M C, the term that cancels)."""
    b = rod(6, mass)
    M_full = b.mass_matrix()
    ms = mode_set(b, "2N2C", constraint_dofs=("2y", "4y"))
    Phi, psi = ms.Psi[:, :2], ms.Psi[:, 2:]
    fixed = reference_dofs(b, SS)
    C = np.column_stack(
        [constraint_mode(b, fixed, "2y", ["4y"]), constraint_mode(b, fixed, "4y", ["2y"])]
    )
    assert np.abs(Phi.T @ M_full @ psi).max() < 1e-10 * np.abs(Phi.T @ M_full @ C).max()
    np.testing.assert_allclose(
        projector(ms.Psi), projector(np.hstack([Phi, C])), rtol=0, atol=1e-10
    )


@pytest.mark.parametrize(("mass", "n_all"), [("lumped", 7), ("consistent", 12)])
def test_all_normal_modes_span_nodal(mass, n_all):
    """All normal modes span the Nodal coordinates: the free DOFs for
    consistent mass (12 on 4 elements), the 7 free translations (rotations
    condensed exactly, fe.condensation_basis) for lumped mass."""
    b = rod(4, mass)
    nodal = mode_set(b, "Nodal")
    assert nodal.size == n_all
    if mass == "lumped":
        assert nodal.labels == ("2x", "2y", "3x", "3y", "4x", "4y", "5x")
    full = mode_set(b, f"{n_all}N")
    np.testing.assert_allclose(projector(full.Psi), projector(nodal.Psi), rtol=0, atol=1e-10)
    np.testing.assert_allclose(full.frequencies, nodal.frequencies, rtol=1e-10)


@pytest.mark.parametrize("mass", MASSES)
def test_attachment_and_constraint_mode_closed_form(mass):
    """Attachment mode of 2y = deflection under 1 N at x = L/4 (Gere &
    Timoshenko, App. G case 5: v(x) = b x (L^2 - b^2 - x^2) / (6 EI L),
    x <= a, mirrored for x >= a, b = 3L/4); the constraint mode of 2y (unit
    displacement at 2y, interior unloaded) is the same shape scaled to 1 there,
    so 1A and 1C are the same shape up to scale (the paper's finding F1)."""
    b = rod(4, mass)
    fixed = reference_dofs(b, SS)
    a, bb = L / 4, 3 * L / 4
    x = b.x
    v = np.where(
        x <= a,
        bb * x * (L**2 - bb**2 - x**2),
        a * (L - x) * (L**2 - a**2 - (L - x) ** 2),
    ) / (6 * EI * L)
    psi_a = attachment_mode(b, fixed, "2y")
    np.testing.assert_allclose(psi_a[1::3], v, rtol=0, atol=1e-10 * v.max())
    psi_c = constraint_mode(b, fixed, "2y")
    np.testing.assert_allclose(psi_c[1::3], v / v[1], rtol=0, atol=1e-10)
    one_a, one_c = mode_set(b, "1A").Psi[:, 0], mode_set(b, "1C").Psi[:, 0]
    np.testing.assert_allclose(one_c, one_a / one_a[b.dof("2y")], rtol=0, atol=1e-10)


@pytest.mark.parametrize("mass", MASSES)
def test_1n1a_and_1n1c_span_the_same_space(mass):
    """RA(2y) and RC(2y) are both the 2y static shape minus normal-mode
    content, so span{N1, RA} = span{N1, RC} (the paper's finding F2 setup)."""
    b = rod(4, mass)
    pa = projector(mode_set(b, "1N1A").Psi)
    pc = projector(mode_set(b, "1N1C").Psi)
    np.testing.assert_allclose(pa, pc, rtol=0, atol=1e-10)


# ---------------------------------------------------------------------------
# Inertia invariants
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("mass", MASSES)
def test_invariants_of_nodal_set(mass):
    """Nodal set: M_ff = Psi^T M Psi; mass = rho A L = 7.562e-2 kg;
    c0 = (m L / 2, 0); J0 = m L^2 / 3 for consistent mass (4 Gauss points are
    exact for x^2) and the trapezoid-rule value m L^2 (1/3 + 1/(6 N^2))
    (= 0.34375 m L^2 for N = 4) for lumped mass; G is skew."""
    N = 4
    b = rod(N, mass)
    ms = mode_set(b, "Nodal")
    inv = ms.invariants
    M_full = b.mass_matrix()
    np.testing.assert_allclose(inv.M_ff, ms.Psi.T @ M_full @ ms.Psi, rtol=0, atol=1e-15)
    np.testing.assert_allclose(inv.M_ff, ms.M, rtol=0, atol=1e-15)
    assert inv.mass == pytest.approx(RHO_A * L, rel=1e-14)
    assert inv.mass == pytest.approx(MASS, rel=1e-14)
    np.testing.assert_allclose(inv.c0, [MASS * L / 2, 0.0], rtol=1e-14, atol=1e-18)
    if mass == "consistent":
        assert inv.J0 == pytest.approx(MASS * L**2 / 3, rel=1e-14)
    else:
        assert inv.J0 == pytest.approx(MASS * L**2 * (1 / 3 + 1 / (6 * N**2)), rel=1e-14)
        assert inv.J0 == pytest.approx(0.34375 * MASS * L**2, rel=1e-14)
    np.testing.assert_allclose(inv.G, -inv.G.T, rtol=0, atol=1e-15)
    assert np.abs(inv.G).max() > 0.0


@pytest.mark.parametrize("mass", MASSES)
@pytest.mark.parametrize("spec", ["Nodal", "1N1C", "2N1A"])
def test_invariants_are_rigid_field_projections(mass, spec):
    """The shape functions reproduce rigid fields exactly, so (rows of the
    full-DOF vectors): C = [r_x, r_y]^T M Psi (r_x: u = 1; r_y: v = 1),
    c_sq = Psi^T M u_x (u = x), b0 = Psi^T M r_th (v = x, rotation 1),
    where s0 = (x, 0) and Itilde s0 = (0, x) (Shabana 2005, sec. 5.5)."""
    b = rod(4, mass)
    ms = mode_set(b, spec)
    M = b.mass_matrix()
    rx, ry, ux, rth = (np.zeros(b.ndof) for _ in range(4))
    rx[0::3] = 1.0
    ry[1::3] = 1.0
    ux[0::3] = b.x
    rth[1::3], rth[2::3] = b.x, 1.0
    inv = ms.invariants
    scale = MASS * np.abs(ms.Psi).max()
    np.testing.assert_allclose(inv.C, np.vstack([rx, ry]) @ M @ ms.Psi, atol=1e-14 * scale)
    np.testing.assert_allclose(inv.c_sq, ms.Psi.T @ M @ ux, atol=1e-14 * scale * L)
    np.testing.assert_allclose(inv.b0, ms.Psi.T @ M @ rth, atol=1e-14 * scale * L)


# ---------------------------------------------------------------------------
# Craig-Bampton
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("mass", MASSES)
def test_craig_bampton_axial_interface(mass):
    """craig_bampton(beam, ["5x"], 2): 2 fixed-interface normal modes plus one
    constraint mode. The normal part is M-orthonormal; holding 5x does not
    affect bending, so its frequencies are the simply supported ones; the
    constraint mode of 5x is the uniform bar's linear axial field u = x / L."""
    b = rod(4, mass)
    cb = craig_bampton(b, ["5x"], 2)
    assert cb.Psi.shape == (b.ndof, 3)
    assert cb.labels == ("N1", "N2", "C(5x)")
    Phi = cb.Psi[:, :2]
    np.testing.assert_allclose(Phi.T @ b.mass_matrix() @ Phi, np.eye(2), atol=1e-12)
    assert np.all(Phi[b.dof("5x")] == 0.0)
    _, w_ss = ss_modes(b, 2)
    w_cb = np.sqrt(np.diag(Phi.T @ b.stiffness() @ Phi))
    np.testing.assert_allclose(w_cb, w_ss, rtol=1e-10)
    c = cb.Psi[:, 2]
    np.testing.assert_allclose(c[0::3], b.x / L, rtol=0, atol=1e-12)
    assert np.abs(c[1::3]).max() < 1e-12 and np.abs(c[2::3]).max() < 1e-12 / L


# ---------------------------------------------------------------------------
# Parsing and errors
# ---------------------------------------------------------------------------
def test_parse_set_and_reference_dofs():
    """Set strings as in the paper; simply supported = 1x, 1y, ny (indices
    0, 1, 3 (n - 1) + 1), cantilever = 1x, 1y, 1r."""
    assert parse_set("1N1A(3y)") == [("N", 1, []), ("A", 1, ["3y"])]
    assert parse_set("1n1c") == [("N", 1, []), ("C", 1, [])]
    assert parse_set("nodal") == [("Nodal", 0, [])]
    b = rod(4)
    assert reference_dofs(b, SS) == (0, 1, 13)
    assert reference_dofs(b, "cantilever") == (0, 1, 2)
    assert reference_dofs(b, ["5y", "1x", "1y"]) == (0, 1, 13)
    assert mode_set(b, "1N1A(3y)").labels == ("N1", "RA(3y)")


@pytest.mark.parametrize(
    ("spec", "kwargs", "error", "message"),
    [
        ("1X", {}, ModeSetError, "mode set '1X' does not parse at '1X'"),
        ("abc", {}, ModeSetError, "mode set 'abc' does not parse at 'abc'"),
        ("1N1X", {}, ModeSetError, "mode set '1N1X' does not parse at '1X'"),
        ("", {}, ModeSetError, "mode set '' must be a non-empty string"),
        ("0N", {}, ModeSetError, "mode set '0N': count of N must be >= 1"),
        ("1N1N", {}, ModeSetError, "mode set '1N1N' names a kind twice"),
        ("2A(2y)", {}, ModeSetError, "mode set '2A(2y)': 2A lists 1 DOFs, need 2"),
        ("40N", {}, ModeSetError, "40 normal modes asked for, but the beam has only 7 DOFs"),
        ("1A(9y)", {}, MeshError, "DOF '9y': node 9 does not exist (nodes 1..5)"),
        ("1A(3q)", {}, MeshError, "DOF '3q' does not parse"),
        ("1A", {"attach_dofs": ("9y",)}, MeshError, "DOF '9y': node 9 does not exist"),
        ("1A(1y)", {}, ModeSetError, "attachment mode at DOF 1y: that DOF is held"),
        ("1C(5y)", {}, ModeSetError, "constraint mode at DOF 5y: that DOF is held"),
        ("2A", {"attach_dofs": ("2y", "2y")}, ModeSetError, "DOFs ['2y', '2y'] repeat a DOF"),
        ("1N", {"reference": "pinned"}, ModeSetError, "reference conditions 'pinned'"),
        ("1N", {"reference": ["1x", "1x", "5y"]}, ModeSetError, "repeat a DOF"),
    ],
)
def test_mode_set_errors_name_parameter_and_value(spec, kwargs, error, message):
    """Errors quote the set string, DOF or value (STYLE.md, convention 5)."""
    with pytest.raises(error, match=re.escape(message)):
        mode_set(rod(4, "lumped"), spec, **kwargs)


@pytest.mark.parametrize("spec", ["1A", "1N1A", "1C"])
def test_static_modes_on_a_free_beam_raise(spec):
    """Holding only 1x leaves rigid y translation and rotation: K on the free
    DOFs is singular, so attachment/constraint modes do not exist."""
    with pytest.raises(ModeSetError, match=r"rigid|singular") as info:
        mode_set(rod(4), spec, reference=["1x"])
    assert "1x" in str(info.value) or "2y" in str(info.value)


@pytest.mark.parametrize("mass", MASSES)
def test_dependent_shapes_raise(mass):
    """RA(2y) and RC(2y) are proportional (Phi^T M K^-1 e = W^-2 Phi^T e), so
    '2N1A1C' on the same DOF is singular and must be refused."""
    with pytest.raises(ModeSetError, match=r"RC\(2y\) is a combination of N1, N2, RA\(2y\)"):
        mode_set(rod(4, mass), "2N1A1C")
    with pytest.raises(ModeSetError, match="combination"):
        mode_set(rod(4, mass), "1A1C")


@pytest.mark.parametrize("spec", ["2N2A", "2N2C"])
def test_more_shapes_than_transverse_mass_dofs_raise(spec):
    """4 lumped elements, simply supported: only 2y, 3y, 4y carry transverse
    mass and the rotations follow them statically, so N1, N2 and two static
    bending shapes (at 2y and 4y) are four vectors
    in a 3-dimensional space and must be refused as dependent."""
    kind = spec[-1]
    kwargs = {"attach_dofs" if kind == "A" else "constraint_dofs": ("2y", "4y")}
    with pytest.raises(ModeSetError, match=r"is a combination of N1, N2"):
        mode_set(rod(4, "lumped"), spec, **kwargs)


def test_errors_are_flexdae_errors():
    """Every error above derives from FlexdaeError (and ValueError)."""
    assert issubclass(ModeSetError, FlexdaeError) and issubclass(MeshError, ValueError)


# ---------------------------------------------------------------------------
# Foreshortening shapes (kind F)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("mass", MASSES)
def test_foreshortening_of_first_mode_closed_form(mass):
    """F(N1,N1) of a simply supported beam: u(L) = -1/2 int phi_1'^2 dx.

    The first mode is a sin(pi x / L) to the FE's accuracy (its frequency is
    within 2e-5 on 16 elements), so with a its mid-span value the end moves
    by -pi^2 a^2 / (4 L) (integral of cos^2). Expected within 1e-4; the shape
    is purely axial and zero at node 1.
    """
    beam = rod(16, mass)
    ms = mode_set(beam, "1N1F")
    assert ms.labels == ("N1", "F(N1,N1)")
    phi, F = ms.Psi[:, 0], ms.Psi[:, 1]
    a = phi[beam.dof("9y")]
    expected = -(np.pi**2) * a**2 / (4 * L)
    assert F[beam.dof("17x")] == pytest.approx(expected, rel=1e-4)
    assert np.all(F[1::3] == 0) and np.all(F[2::3] == 0) and F[0] == 0


@pytest.mark.parametrize("mass", MASSES)
def test_foreshortening_relaxes_membrane_strain(mass):
    """v = a psi_1 with u = a^2 F(N1,N1): the membrane strain u' + v'^2/2 averages
    to zero over every element (the nodal F values are the exact integral),
    while without the F shape it is v'^2/2 > 0 everywhere (stiffening.py,
    membrane locking)."""
    from flexdae.modes.stiffening import VonKarman

    beam = rod(16, mass)
    vk = VonKarman(mode_set(beam, "1N1F"))
    a = 0.01  # modal amplitude (a few mm of mid-span deflection)
    u1, v1 = vk.slopes(np.array([a, a**2]))
    eps = (u1 + 0.5 * v1**2).reshape(16, -1)
    w = vk.weight.reshape(16, -1)
    element_mean = (eps * w).sum(axis=1) / w.sum(axis=1)
    scale = np.abs(0.5 * v1**2).max()
    assert np.abs(element_mean).max() < 1e-10 * scale
    u0, v0 = vk.slopes(np.array([a, 0.0]))
    assert np.all(u0 + 0.5 * v0**2 >= 0) and (0.5 * v0**2).max() == pytest.approx(scale)


def test_foreshortening_errors():
    beam = rod(4)
    with pytest.raises(ModeSetError, match="take no DOFs"):
        mode_set(beam, "1N1F(5x)")
    with pytest.raises(ModeSetError, match="pairs"):
        mode_set(beam, "1N2F")
    with pytest.raises(ModeSetError, match="held axial DOF"):
        mode_set(beam, "1N1F", reference=["1x", "1y", "5x", "5y"])
