"""The geometrically exact (co-rotational) beam against closed forms and invariants.

Static tests solve K q + f_nl(q) = F by Newton with ``ExactBeam`` (the
element functions the DAE evaluates, uncompiled); the references share no
code with flexdae:

- pure bending: a cantilever under an end moment M bends into a circle of
  radius EI / M (constant curvature), tip (R sin phi, R (1 - cos phi)),
  phi = M L / EI; at phi = 2 pi it closes on itself;
- a cantilever under a tip load P (fixed direction): the elastica
  theta'' = -(P L^2 / EI) cos theta, theta(0) = 0, theta'(L) = 0, solved here
  with scipy's solve_bvp and checked against the table of Bisshopp & Drucker
  (Quart. Appl. Math. 3, 1945) as reprinted by Mattiasson (IJNME 17, 1981);
- objectivity: a rigid rotation of a deformed beam leaves its energy
  unchanged (to round-off) and rotates its nodal forces;
- linear, von Karman and exact agree at small slopes and part as the load grows.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_bvp

import flexdae as fd
from flexdae.dae import equations as eq
from flexdae.modes.stiffening import ExactBeam, VonKarman

E, AREA, INERTIA, LENGTH = 2.0e11, 1e-4, 1e-8, 1.0
EI = E * INERTIA
# The elastica is inextensible; the beam stretches by N / EA (1e-4 at P L^2 / EI = 1
# with AREA). Against it, an axially stiff section: EA L^2 / EI = 1e8, strains <= 5e-8.
STIFF_AREA = 1e-2

# Bisshopp & Drucker (1945) / Mattiasson (1981): P L^2 / EI -> (L - x_tip) / L, y_tip / L
ELASTICA_TABLE = {1.0: (0.05643, 0.30172), 2.0: (0.16064, 0.49346), 5.0: (0.38763, 0.71379)}


def cantilever(elements, mass="consistent", rotations="condensed", area=AREA):
    beam = fd.Beam(LENGTH, elements, fd.Section(area, INERTIA), fd.Material(E, 7800.0), mass=mass)
    return beam, fd.mode_set(beam, "Nodal", reference="cantilever", rotations=rotations)


def static(modes, energy, F, steps=20):
    """K q + f_nl(q) = F by Newton, the load applied in ``steps`` increments."""
    q = np.zeros(modes.size)
    for k in range(1, steps + 1):
        for _ in range(50):
            r = F * k / steps - modes.K @ q - (energy.force(q) if energy else 0.0)
            if np.abs(r).max() <= 1e-8 * np.abs(F).max():  # above the round-off of K q
                break
            Kt = modes.K + (energy.tangent(q) if energy else 0.0)
            q += np.linalg.solve(Kt, r)
        else:
            raise AssertionError(f"Newton did not converge (residual {np.abs(r).max():.2e})")
    return modes.Psi @ q


def tip(beam, d):
    n = beam.elements
    return np.array([LENGTH + d[3 * n], d[3 * n + 1]]), d[3 * n + 2]


def elastica(alpha):
    """Tip (x, y) / L of a cantilever under a tip load P, alpha = P L^2 / EI."""

    def f(s, y):  # theta, theta', x, y
        return np.vstack([y[1], -alpha * np.cos(y[0]), np.cos(y[0]), np.sin(y[0])])

    def bc(a, b):
        return np.array([a[0], b[1], a[2], a[3]])

    s = np.linspace(0, 1, 401)
    y0 = np.zeros((4, s.size))
    y0[2] = s
    sol = solve_bvp(f, bc, s, y0, tol=1e-10, max_nodes=100000)
    assert sol.status == 0
    return sol.y[2, -1], sol.y[3, -1]


@pytest.mark.parametrize("mass,rotations", [("consistent", "condensed"), ("lumped", "coordinates")])
def test_end_moment_closes_a_circle(mass, rotations):
    """M L / EI = 2 pi rolls the cantilever into a full circle: the tip returns to the
    root with a rotation of 2 pi (exact for any mesh: every element bends by the same
    angle, chords of one circle). Tolerance 1e-9 L: Newton's round-off."""
    beam, modes = cantilever(8, mass, rotations)
    F = np.zeros(modes.size)
    F[modes.labels.index(f"{beam.n_nodes}r")] = 2 * np.pi * EI / LENGTH
    pos, rot = tip(beam, static(modes, ExactBeam(modes), F, steps=40))
    assert np.linalg.norm(pos) < 1e-9 * LENGTH
    assert rot == pytest.approx(2 * np.pi, abs=1e-9)


def test_end_moment_tip_converges_as_h_to_the_fourth():
    """A quarter circle (phi = pi/2): the tip against R (sin phi, 1 - cos phi). The end
    section turns by M L / EI exactly; the nodes lie on a circle whose radius is off by
    O(phi_e^4) (the shallow-arch membrane strain shortens each chord by le phi_e^2 / 24,
    the chord of an arc to that order): measured errors 7.0e-7, 4.4e-8, 2.7e-9 L on 8,
    16, 32 elements, rates 4.0 (4 +- 0.1 asserted)."""
    phi = np.pi / 2
    R = LENGTH / phi
    exact = R * np.array([np.sin(phi), 1 - np.cos(phi)])
    errors = []
    for n in (8, 16, 32):
        beam, modes = cantilever(n)
        F = np.zeros(modes.size)
        F[modes.labels.index(f"{beam.n_nodes}r")] = phi * EI / LENGTH
        pos, rot = tip(beam, static(modes, ExactBeam(modes), F))
        assert rot == pytest.approx(phi, rel=1e-9)
        errors.append(np.linalg.norm(pos - exact) / LENGTH)
    assert errors[0] < 2e-6
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(rates - 4.0) < 0.1), rates


def test_elastica_reference_matches_bisshopp_drucker():
    """The test's own elastica solver against the published table (5 digits)."""
    for alpha, (dx, dy) in ELASTICA_TABLE.items():
        x, y = elastica(alpha)
        assert 1 - x == pytest.approx(dx, abs=1e-5)
        assert y == pytest.approx(dy, abs=1e-5)


@pytest.mark.parametrize("alpha", [1.0, 5.0])
def test_large_tip_load_against_the_elastica(alpha):
    """Tip load P L^2 / EI = 1 and 5 (tip rotations of 26 and 70 degrees): the exact beam
    on 8 and 16 elements within 1e-5 L of the elastica (measured 3.5e-7, 3.0e-7 and 8.8e-6,
    3.1e-6): the mesh is converged to the beam's extensibility, which the inextensible
    elastica lacks (axial strain P / EA = 1e-6 and 5e-6 with STIFF_AREA)."""
    x, y = elastica(alpha)
    for n in (8, 16):
        beam, modes = cantilever(n, area=STIFF_AREA)
        F = np.zeros(modes.size)
        F[modes.labels.index(f"{beam.n_nodes}y")] = alpha * EI / LENGTH**2
        pos, _ = tip(beam, static(modes, ExactBeam(modes), F))
        assert np.linalg.norm(pos / LENGTH - [x, y]) < 1e-5


def test_theories_agree_at_small_slopes_and_part_as_the_load_grows():
    """Tip deflection y / L under P L^2 / EI = alpha, 16 consistent elements. At alpha =
    0.01 (slope 0.005) the three theories agree to 1e-4 relative (the geometric terms
    are O(slope^2)); at alpha = 1 (tip rotation 26 degrees) the linear beam (alpha / 3,
    Euler-Bernoulli) is 10.5 % above the elastica, von Karman as well, and the exact beam
    within 1e-5 of it (measured 5.8e-7)."""
    beam, modes = cantilever(16, area=STIFF_AREA)
    k = modes.labels.index(f"{beam.n_nodes}y")
    out = {}
    for alpha in (0.01, 1.0):
        F = np.zeros(modes.size)
        F[k] = alpha * EI / LENGTH**2
        out[alpha] = {
            name: tip(beam, static(modes, en, F))[0][1] / LENGTH
            for name, en in (
                ("linear", None),
                ("vk", VonKarman(modes)),
                ("exact", ExactBeam(modes)),
            )
        }
    small = out[0.01]
    assert small["linear"] == pytest.approx(0.01 / 3, rel=1e-12)
    assert small["vk"] == pytest.approx(small["linear"], rel=1e-4)
    assert small["exact"] == pytest.approx(small["linear"], rel=1e-4)
    big, (_, y_ref) = out[1.0], elastica(1.0)
    assert big["linear"] / y_ref - 1 == pytest.approx(1 / 3 / y_ref - 1, abs=1e-9)
    assert big["linear"] / y_ref - 1 > 0.10
    assert abs(big["exact"] / y_ref - 1) < 1e-5
    # von Karman sees no axial force: the load stays transverse to the body frame and the
    # free end relaxes the membrane strain, so it misses what turns the section and is as
    # far off as the linear beam
    assert big["vk"] == pytest.approx(big["linear"], rel=1e-6)


def test_rigid_rotation_is_objective():
    """Energy of a deformed beam (slopes up to 0.6 rad) unchanged by a rigid rotation of
    the whole deformed shape (nodes rotated about the origin, sections turned by the
    same angle) to 1e-12 relative; the nodal forces turn with it. Full free mesh (Psi =
    I): the element functions alone."""
    beam = fd.Beam(LENGTH, 6, fd.Section(AREA, INERTIA), fd.Material(E, 7800.0))
    modes = fd.mode_set(beam, "Nodal", reference="cantilever", rotations="coordinates")
    en = ExactBeam(modes)
    ed, Psi = en.element_data(), np.eye(beam.ndof)
    K = beam.stiffness()
    rng = np.random.default_rng(7)
    X = np.column_stack([beam.x, np.zeros(beam.n_nodes)])
    d = np.zeros(beam.ndof)
    d[0::3] = 0.02 * rng.standard_normal(beam.n_nodes)
    d[1::3] = 0.2 * np.sin(2.0 * beam.x) + 0.01 * rng.standard_normal(beam.n_nodes)
    d[2::3] = 0.6 * rng.uniform(-1, 1, beam.n_nodes)

    def energy_force(dd):
        e, f = eq.nl_projected(Psi, eq.basis_selection(Psi), beam.elements, ed, dd)
        return e + 0.5 * dd @ K @ dd, f + K @ dd

    U0, f0 = energy_force(d)
    for a in (0.3, 2.0, -4.0):
        c, s = np.cos(a), np.sin(a)
        P = (X + d.reshape(-1, 3)[:, :2]) @ np.array([[c, s], [-s, c]])
        dr = np.zeros_like(d)
        dr[0::3], dr[1::3] = P[:, 0] - X[:, 0], P[:, 1] - X[:, 1]
        dr[2::3] = d[2::3] + a
        U, f = energy_force(dr)
        assert U == pytest.approx(U0, rel=1e-12)
        fxy0, fxy = f0.reshape(-1, 3)[:, :2], f.reshape(-1, 3)[:, :2]
        np.testing.assert_allclose(
            fxy, fxy0 @ np.array([[c, s], [-s, c]]), atol=1e-9 * abs(f0).max()
        )
        np.testing.assert_allclose(f[2::3], f0[2::3], atol=1e-9 * abs(f0).max())


def test_element_gradient_and_tangent_against_differences():
    """cr_element's force is the gradient of its energy and its K the Jacobian of the
    force (central differences, 1e-6 relative), at a strongly deformed element."""
    beam = fd.Beam(LENGTH, 4, fd.Section(AREA, INERTIA), fd.Material(E, 7800.0))
    le, ke = beam.element_length, beam.element_stiffness()
    de = np.array([0.001, -0.02, 0.7, -0.03, 0.05, -1.1])
    e0, f0, K0 = eq.cr_element(de, le, ke, True)
    h = 1e-7
    for j in range(6):
        dp, dm = de.copy(), de.copy()
        dp[j] += h
        dm[j] -= h
        ep, fp, _ = eq.cr_element(dp, le, ke, True)
        em, fm, _ = eq.cr_element(dm, le, ke, True)
        assert (ep - em) / (2 * h) == pytest.approx(f0[j], rel=1e-6, abs=1e-6 * abs(f0).max())
        np.testing.assert_allclose(
            (fp - fm) / (2 * h), K0[:, j], rtol=1e-6, atol=1e-6 * abs(K0).max()
        )


def test_rate_rows_derivative_against_differences():
    """nl_projected_rate: the rate K_t v and its q-derivative (central differences of the
    rate, 1e-6 relative), on a lumped Nodal set with rotations as coordinates."""
    beam, modes = cantilever(4, "lumped", "coordinates")
    en = ExactBeam(modes)
    rng = np.random.default_rng(3)
    q = 0.05 * rng.standard_normal(modes.size)
    v = rng.standard_normal(modes.size)
    args = (en.Psi, en.sel, en.elements, en.element_data())
    rate, D = eq.nl_projected_rate(*args, q, v, True)
    np.testing.assert_allclose(rate, en.tangent(q) @ v, rtol=1e-12, atol=1e-12 * abs(rate).max())
    h = 1e-7
    for j in range(modes.size):
        qp, qm = q.copy(), q.copy()
        qp[j] += h
        qm[j] -= h
        fd_col = (
            eq.nl_projected_rate(*args, qp, v, False)[0]
            - eq.nl_projected_rate(*args, qm, v, False)[0]
        ) / (2 * h)
        np.testing.assert_allclose(D[:, j], fd_col, rtol=1e-5, atol=1e-6 * abs(D).max())


@pytest.mark.parametrize("mass", ["lumped", "consistent"])
def test_nodal_basis_gathered_equals_the_dense_projection(mass):
    """A nodal basis is applied as a gather/scatter (``equations.basis_selection``);
    applied as the dense matrix Psi it is, energy, force, tangent and the rate rows
    agree to round-off (1e-12 relative), and a modal basis is recognised as dense."""
    beam, modes = cantilever(6, mass, "coordinates")
    en = ExactBeam(modes)
    assert (en.sel >= -1).all() and (en.sel >= 0).sum() == modes.size
    dense = np.full_like(en.sel, eq.DENSE_BASIS)
    rng = np.random.default_rng(11)
    q = 0.05 * rng.standard_normal(modes.size)
    v = rng.standard_normal(modes.size)
    ed = en.element_data()
    sel_a, sel_b = en.sel, dense
    ea, fa = eq.nl_projected(en.Psi, sel_a, en.elements, ed, q)
    eb, fb = eq.nl_projected(en.Psi, sel_b, en.elements, ed, q)
    assert ea == pytest.approx(eb, rel=1e-12)
    np.testing.assert_allclose(fa, fb, rtol=0, atol=1e-12 * abs(fb).max())
    Ka = eq.nl_projected_tangent(en.Psi, sel_a, en.elements, ed, q)
    Kb = eq.nl_projected_tangent(en.Psi, sel_b, en.elements, ed, q)
    np.testing.assert_allclose(Ka, Kb, rtol=0, atol=1e-12 * abs(Kb).max())
    ra, Da = eq.nl_projected_rate(en.Psi, sel_a, en.elements, ed, q, v, True)
    rb, Db = eq.nl_projected_rate(en.Psi, sel_b, en.elements, ed, q, v, True)
    np.testing.assert_allclose(ra, rb, rtol=0, atol=1e-12 * abs(rb).max())
    np.testing.assert_allclose(Da, Db, rtol=0, atol=1e-12 * abs(Db).max())
    modal = fd.mode_set(beam, "2N", reference="cantilever")
    assert (eq.basis_selection(modal.Psi) == eq.DENSE_BASIS).all()


def test_condensed_lumped_nodal_is_refused_by_the_exact_theory():
    beam, modes = cantilever(4, "lumped", "condensed")
    with pytest.raises(fd.InputError, match="rotations='coordinates'"):
        fd.FlexibleBody("rod", modes, beam_theory="exact")
    with pytest.raises(fd.InputError, match="beam_theory"):
        fd.FlexibleBody("rod", modes, beam_theory="exakt")
