"""Exported internal forces follow the body's beam theory (flexdae.post.export, issue 14).

The case: a simply supported beam-column in tension. The paper's connecting
rod (tests/models.py: L = 0.3048 m, solid circle d = 6.35e-3 m,
E = 2.0e11 Pa) on the "Nodal" set with the consistent mass (its rotations are
coordinates, so the static solve is the plain finite-element model), node 1
pinned (x, y), node n on a roller (y); an axial pull P at node n (along body
x, a dead load) and a transverse load Q at the mid-span node. Statics
K q + f_nl(q) = F by Newton with the body's own energy (``VonKarman``,
``ExactBeam``: the element functions of the DAE), as in test_exact_beam.py.

Closed form (Timoshenko & Gere, *Theory of Elastic Stability*, 2nd ed.,
1961, sec. 1.2, the beam-column with a concentrated load, with the axial
force reversed: compression P -> tension -P turns the trigonometric functions
into hyperbolic ones): with k = sqrt(P / EI), EI w'''' - P w'' = Q delta(x -
L/2), w = M = 0 at both ends, for x <= L/2

    M(x) = EI w'' = -Q sinh(k x) / (2 k cosh(k L / 2)),
    w(x) = Q / (2 P) (x - sinh(k x) / (k cosh(k L / 2))),

symmetric about mid-span, and the axial force N = P (no distributed axial
load). Here k L = 4 (P = 16 EI / L^2 = 2749 N) and Q = 0.05 P: end slope
0.018, mid-span deflection 1.97 mm. Von Karman's transverse equilibrium with
N = P is exactly this equation, so its forces converge to the closed form
with the mesh; the exact beam's statics differ from it by O(slope^2).

What the theories' N is and why it matters: a von Karman beam in tension
carries N = EA (u' + v'^2/2), so the linear EA u' the export reported before
misses EA v'^2/2 -- up to 38 % of P here, at the supports (the rod is
slender, EA / P = 2300).
"""

from __future__ import annotations

import numpy as np
import pytest

import flexdae as fd
from flexdae.modes.stiffening import ExactBeam, VonKarman
from flexdae.post.export import beams_from_model, element_forces
from tests.models import ROD_DIAMETER, ROD_LENGTH, slider_crank

L = ROD_LENGTH  # [m]
SECTION = fd.Section.circle(ROD_DIAMETER)
E = 2.0e11  # [Pa]
EI, EA = E * SECTION.second_moment, E * SECTION.area  # [N m^2], [N]
K_L = 4.0  # k L
P = K_L**2 * EI / L**2  # [N] axial tension, 2749 N
K = K_L / L  # [1/m]
Q_RATIO = 0.05  # Q / P


def moment_closed_form(x, Q):
    """M(x) = EI w'' [N m] of the beam-column (module docstring), any x in [0, L]."""
    xs = np.minimum(x, L - x)
    return -Q * np.sinh(K * xs) / (2 * K * np.cosh(K * L / 2))


def deflection_closed_form(x, Q):
    """w(x) [m] of the beam-column (module docstring)."""
    xs = np.minimum(x, L - x)
    return Q / (2 * P) * (xs - np.sinh(K * xs) / (K * np.cosh(K * L / 2)))


def beam_column(elements: int, energy_class, Q_ratio: float = Q_RATIO):
    """Static solution: (beam, energy, nodal DOF vector d (ndof,), Q)."""
    beam = fd.Beam(L, elements, SECTION, fd.Material(E, 7800.0), mass="consistent")
    modes = fd.mode_set(beam, "Nodal")  # simply supported: node 1 x, y and node n y held
    energy = energy_class(modes)
    Q = Q_ratio * P
    F = np.zeros(modes.size)
    F[modes.labels.index(f"{beam.n_nodes}x")] = P
    F[modes.labels.index(f"{elements // 2 + 1}y")] = Q
    q = np.zeros(modes.size)
    for step in range(1, 11):  # the load in 10 increments, Newton in each
        for _ in range(50):
            r = F * step / 10 - modes.K @ q - energy.force(q)
            if np.abs(r).max() <= 1e-10 * np.abs(F).max():
                break
            q += np.linalg.solve(modes.K + energy.tangent(q), r)
        else:
            raise AssertionError(f"Newton did not converge (residual {np.abs(r).max():.2e})")
    return beam, energy, modes.Psi @ q, Q


def nodal_moments(out) -> np.ndarray:
    """M at every node [N m]: each element's start moment, the last element's end."""
    return np.concatenate([out["bending_moment_start"], out["bending_moment_end"][-1:]])


def mean_half_slope_squared(beam, d) -> np.ndarray:
    """mean over each element of v'^2 / 2 [-], written here from the cubic Hermite
    shape functions (v = H1 v1 + h H2 r1 + H3 v2 + h H4 r2) and a 4-point Gauss rule
    (exact: the integrand has degree 4)."""
    h = beam.element_length
    g, w = np.polynomial.legendre.leggauss(4)
    s, w = 0.5 * (g + 1), 0.5 * w
    dH = np.stack([-6 * s + 6 * s**2, 1 - 4 * s + 3 * s**2, 6 * s - 6 * s**2, 3 * s**2 - 2 * s])
    out = []
    for e in range(beam.elements):
        v1, r1, v2, r2 = d[3 * e + 1], d[3 * e + 2], d[3 * e + 4], d[3 * e + 5]
        slope = (dH[0] * v1 + h * dH[1] * r1 + dH[2] * v2 + h * dH[3] * r2) / h
        out.append(0.5 * w @ slope**2)
    return np.array(out)


def linear_axial_force(beam, d) -> np.ndarray:
    """EA u' of every element [N] (what the export reported for every theory before)."""
    u = d[0::3]
    return EA * np.diff(u) / beam.element_length


# -- von Karman: the closed form, converging with the mesh ------------------------------
@pytest.fixture(scope="module")
def von_karman_meshes():
    return {n: beam_column(n, VonKarman) for n in (8, 16, 32)}


def test_von_karman_axial_force_is_the_tension_and_carries_the_slope_term(von_karman_meshes):
    """N = P in every element (closed form; von Karman's axial equilibrium is exact
    element by element, measured 4e-13 relative), and N - EA u' = EA mean(v'^2)/2
    from the independent quadrature (to 1e-9 P): the term the linear formula
    missed, up to 38 % of P in the end elements here (asserted > 30 %)."""
    for beam, energy, d, _ in von_karman_meshes.values():
        N = element_forces(energy, d)["axial_force"]
        np.testing.assert_allclose(N, P, rtol=1e-10)
        term = EA * mean_half_slope_squared(beam, d)
        np.testing.assert_allclose(N - linear_axial_force(beam, d), term, rtol=0, atol=1e-9 * P)
        assert term.max() > 0.30 * P


def test_von_karman_moments_converge_to_the_beam_column_closed_form(von_karman_meshes):
    """Nodal bending moments, mid-span deflection and element shear against the
    closed form, max error relative to the peak: measured (8, 16, 32 elements)
    M 3.6e-5, 2.3e-6, 1.4e-7 -- fourth order (fitted rate 3.97) -- and w(L/2)
    3.3e-5, 2.1e-6, 1.3e-7, V 2.2e-5, 1.4e-6, 8.7e-8 (against the closed form's
    secant (M(x2) - M(x1)) / Le, relative to Q / 2). Asserted: the fitted rate of M
    in [3.5, 4.5] and the 16-element errors below 5e-6 (M, w, V)."""
    err_m = {}
    for n, (beam, energy, d, Q) in von_karman_meshes.items():
        out = element_forces(energy, d)
        M_ref = moment_closed_form(beam.x, Q)
        err_m[n] = np.abs(nodal_moments(out) - M_ref).max() / np.abs(M_ref).max()
        if n == 16:
            w_ref = deflection_closed_form(L / 2, Q)
            assert abs(d[3 * (n // 2) + 1] / w_ref - 1) < 5e-6
            V_ref = np.diff(M_ref) / beam.element_length
            assert np.abs(out["shear_force"] - V_ref).max() < 5e-6 * Q / 2
            assert err_m[n] < 5e-6
    rate = -np.polyfit(np.log(list(err_m)), np.log(list(err_m.values())), 1)[0]
    assert 3.5 < rate < 4.5


def test_stresses_use_the_theory_axial_force(von_karman_meshes):
    """max_normal_stress = |N| / A + max |M| c / I with the theory's N (= P here)."""
    beam, energy, d, _ = von_karman_meshes[16]
    out = element_forces(energy, d)
    expected = P / SECTION.area + out["max_bending_stress"]
    np.testing.assert_allclose(out["max_normal_stress"], expected, rtol=1e-12)


# -- the exact beam: the statics of its deformed configuration ---------------------------
def left_reaction(beam, d, Q) -> np.ndarray:
    """The support reaction (Rx, Ry) [N] at node 1 from the equilibrium of the whole
    beam in its deformed configuration: Rx = -P; moments about node 1 (at the origin)
    of the roller's vertical reaction at the deformed tip and of Q at the deformed
    mid-span node give the roller's reaction, Ry the rest."""
    n, m = beam.n_nodes - 1, beam.elements // 2
    x_tip, x_mid = L + d[3 * n], beam.x[m] + d[3 * m]
    roller = -Q * x_mid / x_tip
    return np.array([-P, -Q - roller])


def test_exact_forces_are_the_statics_of_the_deformed_beam():
    """Every element left of the load transmits the reaction R of node 1 (elements are
    loaded only at their nodes), so in the deformed configuration, with the chord
    direction (c, s) of each element and r_j the deformed node positions:

        N_e = -R . (c, s),   V_e = R_y c - R_x s,   M(x_j) = r_j x R = X_j R_y - Y_j R_x

    (exact statics for any deflection). The co-rotational forces satisfy them to
    1e-10 relative (measured 4e-13, 9e-13, 2e-12; Newton to 1e-10 of the load);
    they differ from EA u' by the slope term, EA mean(v'^2)/2 to 2e-3 of it
    (measured 4.1e-4: the rest is O(slope^4) and u'^2/2), up to 38 % of P."""
    beam, energy, d, Q = beam_column(16, ExactBeam)
    out = element_forces(energy, d)
    R = left_reaction(beam, d, Q)
    left = np.arange(beam.elements // 2)
    X = beam.x + d[0::3]
    Y = d[1::3]
    dx, dy = np.diff(X), np.diff(Y)
    chord = np.hypot(dx, dy)
    c, s = dx / chord, dy / chord
    np.testing.assert_allclose(out["axial_force"][left], -(R[0] * c + R[1] * s)[left], rtol=1e-10)
    V = R[1] * c - R[0] * s
    np.testing.assert_allclose(out["shear_force"][left], V[left], rtol=0, atol=1e-10 * Q)
    M = nodal_moments(out)
    M_statics = X * R[1] - Y * R[0]
    mid = beam.elements // 2
    scale = np.abs(M_statics[: mid + 1]).max()
    np.testing.assert_allclose(M[: mid + 1], M_statics[: mid + 1], rtol=0, atol=1e-10 * scale)
    term = EA * mean_half_slope_squared(beam, d)
    extra = out["axial_force"] - linear_axial_force(beam, d)
    np.testing.assert_allclose(extra, term, rtol=2e-3)
    assert term.max() > 0.30 * P


def moment_extensible(x, Q):
    """M(x) [N m] of the beam-column whose axis stretches by eps = P / EA, at small slopes.

    The co-rotational beam measures curvature per unit undeformed length s and
    stretches: the lever arms are X = (1 + eps) s and dY/ds = (1 + eps) theta, so
    M = X R_y + P Y gives M'' = (1 + eps) k^2 M and M'(L/2-) = -(1 + eps) Q / 2:
    the closed form above with k -> k sqrt(1 + eps), Q -> (1 + eps) Q (the plane
    extensible beam of Reissner, ZAMP 23, 1972, linearised in the slope).
    """
    eps = P / EA
    k = K * np.sqrt(1 + eps)
    xs = np.minimum(x, L - x)
    return -(1 + eps) * Q * np.sinh(k * xs) / (2 * k * np.cosh(k * L / 2))


def test_exact_moments_converge_to_the_extensible_closed_form_and_part_as_slope_squared():
    """Exact beam, 32 elements, max nodal moment error relative to the peak, against
    ``moment_extensible``: at Q = 0.005 P (end slope 1.8e-3) measured 6.8e-7,
    asserted < 2e-6 (the mesh error of 16 and 64 elements: 7.6e-7, 6.4e-7: it is the
    slope^2 remainder); at Q = 0.05 P 5.9e-5, the O(slope^2) geometry the linearised
    closed form leaves out: the ratio of the two is asserted in [60, 130] (slope^2:
    100; measured 86). Against the inextensible closed form (T&G) the exact beam is
    2.5e-4 off at small slopes (its axis stretches by P / EA = 4.3e-4), asserted
    > 1e-4: the forces resolve what the theory changes."""
    err = {}
    for ratio in (0.005, 0.05):
        beam, energy, d, Q = beam_column(32, ExactBeam, ratio)
        M = nodal_moments(element_forces(energy, d))
        M_ref = moment_extensible(beam.x, Q)
        err[ratio] = np.abs(M - M_ref).max() / np.abs(M_ref).max()
        if ratio == 0.005:
            M_tg = moment_closed_form(beam.x, Q)
            assert np.abs(M - M_tg).max() / np.abs(M_tg).max() > 1e-4
    assert err[0.005] < 2e-6
    assert 60 < err[0.05] / err[0.005] < 130


# -- the linear theory: unchanged ---------------------------------------------------------
def test_linear_body_forces_unchanged():
    """A plain Beam is the linear theory: f = k_e u_e, N = f[3], V = f[1], M(0) = -f[2],
    M(Le) = f[5] (the formulas before issue 14), to round-off, on arbitrary nodal
    displacements; and a von Karman body with no transverse displacement (v' = 0)
    reports the same forces."""
    beam = fd.Beam(L, 6, SECTION, fd.Material(E, 7800.0), mass="consistent")
    rng = np.random.default_rng(14)
    u = rng.normal(scale=1e-4, size=(3, beam.ndof))
    f = u[:, beam.element_dofs()] @ beam.element_stiffness().T
    out = element_forces(beam, u)
    scale_f, scale_m = np.abs(f[..., [0, 1, 3, 4]]).max(), np.abs(f[..., [2, 5]]).max()
    np.testing.assert_array_equal(out["axial_force"], f[..., 3])
    np.testing.assert_array_equal(out["bending_moment_start"], -f[..., 2])
    np.testing.assert_array_equal(out["bending_moment_end"], f[..., 5])
    np.testing.assert_allclose(out["shear_force"], f[..., 1], rtol=0, atol=1e-12 * scale_f)
    axial = u.copy()
    axial[:, 1::3] = axial[:, 2::3] = 0.0
    vk = element_forces(VonKarman(fd.mode_set(beam, "Nodal")), axial)
    lin = element_forces(beam, axial)
    for key in lin:
        np.testing.assert_allclose(vk[key], lin[key], rtol=1e-12, atol=1e-12 * scale_m)


def test_beams_from_model_hands_out_each_body_theory():
    """The export's beams: a Beam for a linear body, its energy for the others, so
    that VTU cell data and reports follow ``beam_theory``."""

    for theory, kind in (("linear", fd.Beam), ("von-karman", VonKarman), ("exact", ExactBeam)):
        beams = beams_from_model(slider_crank(coords="Nodal", elements=4, beam_theory=theory))
        assert isinstance(beams["rod"], kind)
    with pytest.raises(fd.InputError, match="BeamEnergy"):
        element_forces("rod", np.zeros(15))
