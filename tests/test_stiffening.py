"""Checks of the von Karman geometric stiffening (flexdae.modes.stiffening).

Closed forms for the continuous Euler-Bernoulli beam with the second-order
axial strain u' + v'^2/2 (Timoshenko & Gere, *Theory of Elastic Stability*,
1961, sec. 2.1; Blevins, *Formulas for Natural Frequency and Mode Shape*,
1979, table 8-1 and sec. 8.6 for the beam under tension), derivative checks
by central differences, and an energy quadrature written independently here.

The beam is the paper's connecting rod (tests/models.py): L = 0.3048 m,
solid circle d = 6.35e-3 m, E = 2.0e11 Pa, mass 0.07562 kg; simply supported
(node 1 x, y and node n y held, node n x free) unless stated.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
import scipy.linalg as sla

from flexdae.errors import InputError
from flexdae.fem.beam import Beam, Material, Section, parse_dof
from flexdae.mbs.bodies import FlexibleBody
from flexdae.modes import stiffening
from flexdae.modes.sets import mode_set
from flexdae.modes.stiffening import VonKarman
from tests.models import ROD_DIAMETER, ROD_LENGTH, ROD_MASS

L = ROD_LENGTH  # [m]
E = 2.0e11  # [Pa], the case's youngs_modulus default
SECTION = Section.circle(ROD_DIAMETER)
RHO = ROD_MASS / (L * SECTION.area)  # [kg/m^3]
MATERIAL = Material(E, RHO)
EA = E * SECTION.area  # [N]
EI = E * SECTION.second_moment  # [N m^2]
RHO_A = RHO * SECTION.area  # [kg/m]
P_EULER = np.pi**2 * EI / L**2  # [N], pinned-pinned (Timoshenko & Gere eq. 2-3): 1695.76 N


def rod(elements: int, mass: str = "lumped") -> Beam:
    return Beam(L, elements, SECTION, MATERIAL, mass=mass)


@functools.cache
def nodal_set(elements: int):
    """The lumped "Nodal" set of the rod (cached: 64 elements take ~0.2 s)."""
    return mode_set(rod(elements), "Nodal")


def nodal_dofs(ms) -> np.ndarray:
    """Global DOF index of each coordinate of a "Nodal" set, shape (m,)."""
    return np.array([parse_dof(lab, ms.beam.n_nodes) for lab in ms.labels])


def prestrain(ms, eps0: float) -> np.ndarray:
    """Coordinates of a "Nodal" set for u = eps0 x, v = 0."""
    dofs = nodal_dofs(ms)
    q = np.zeros(ms.size)
    axial = dofs % 3 == 0
    q[axial] = eps0 * ms.beam.x[dofs[axial] // 3]
    return q


def rel(a, b) -> float:
    """max |a - b| / max |b|."""
    return float(np.max(np.abs(np.asarray(a) - b)) / np.max(np.abs(b)))


def smooth_state(ms, rng, v_amp=3e-3, u_amp=1e-4) -> np.ndarray:
    """Coordinates whose nodal field has |v'| up to ~0.1 and |u'| ~ 1e-3.

    Least-squares fit of the basis to a random smooth field (three sine
    harmonics in v with random amplitudes, a random polynomial in u), so
    that modal and nodal sets see deformations of the same size.
    """
    x = ms.beam.x / L
    d = np.zeros(ms.beam.ndof)
    cv = rng.standard_normal(3)
    cv /= np.linalg.norm(cv)
    d[1::3] = v_amp * sum(c * np.sin((k + 1) * np.pi * x) for k, c in enumerate(cv))
    d[2::3] = v_amp * sum(
        c * (k + 1) * np.pi / L * np.cos((k + 1) * np.pi * x) for k, c in enumerate(cv)
    )
    d[0::3] = u_amp * (rng.standard_normal() * x + rng.standard_normal() * x**2)
    d[list(ms.fixed)] = 0.0
    return np.linalg.lstsq(ms.Psi, d, rcond=None)[0]


# ---------------------------------------------------------------------------
# 1. derivatives
# ---------------------------------------------------------------------------
SETS_FOR_DERIVATIVES = [
    (16, "lumped", "Nodal"),
    (16, "consistent", "Nodal"),
    (8, "lumped", "3N1C(9x)"),
    (4, "lumped", "1N2C(2y,5x)"),
    (64, "lumped", "Nodal"),  # m = 127
]


@pytest.mark.parametrize("membrane", ["element", "pointwise"])
@pytest.mark.parametrize("elements, mass, spec", SETS_FOR_DERIVATIVES)
def test_force_is_gradient_and_tangent_is_jacobian(elements, mass, spec, membrane):
    """force = d energy / dq and tangent = d force / dq by central differences.

    The energy is a quartic polynomial in q, so with the step h_j = 1e-4 |q_j|
    per coordinate the O(h^2) truncation error of the central difference is
    ~1e-8 of the derivative; the tolerance 1e-6 (the brief's) leaves room for
    round-off (measured 1e-9 .. 5e-8).
    """
    ms = nodal_set(elements) if elements == 64 else mode_set(rod(elements, mass), spec)
    vk = VonKarman(ms, membrane=membrane)
    q = smooth_state(ms, np.random.default_rng(elements))
    h = 1e-4 * np.maximum(np.abs(q), 1e-3 * np.abs(q).max())
    steps = np.diag(h)
    grad = np.array([(vk.energy(q + s) - vk.energy(q - s)) / (2 * hj) for s, hj in zip(steps, h)])
    jac = np.array([(vk.force(q + s) - vk.force(q - s)) / (2 * hj) for s, hj in zip(steps, h)]).T
    f, Kt = vk.force(q), vk.tangent(q)
    assert f.shape == (ms.size,) and Kt.shape == (ms.size, ms.size)
    assert rel(grad, f) < 1e-6
    assert rel(jac, Kt) < 1e-6
    assert rel(Kt, Kt.T) < 1e-13
    # the nonlinear part is not negligible at this state (else the test is void)
    assert np.abs(f).max() > 0.1 * np.abs(ms.K @ q).max()


# ---------------------------------------------------------------------------
# 2. the energy against an independent quadrature
# ---------------------------------------------------------------------------
def von_karman_energy_simpson(beam: Beam, d: np.ndarray, n_sub: int = 400, membrane="pointwise"):
    """Total and nonlinear von Karman energy [J] of nodal DOFs d, by Simpson.

    ``membrane="element"``: the membrane strain is its element mean,
    du + mean(v'^2)/2 (the mean by the same Simpson rule).

    Written without flexdae's shape functions: per element, u is the line
    through (0, u1), (Le, u2) and v the cubic with v(0) = v1, v'(0) = r1,
    v(Le) = v2, v'(Le) = r2 (solved from the 4 conditions); composite Simpson
    with n_sub intervals per element. Integrand degree 8: Simpson's error
    (Le/n_sub)^4 f''''/180 is below 1e-10 of the energy here.
    """
    Le = beam.element_length
    x = np.linspace(0.0, Le, n_sub + 1)
    w = np.full(n_sub + 1, 2.0)
    w[1::2] = 4.0
    w[[0, -1]] = 1.0
    w *= Le / n_sub / 3.0
    V = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [1, Le, Le**2, Le**3], [0, 1, 2 * Le, 3 * Le**2]])
    total = extra = 0.0
    for e in range(beam.elements):
        u1, v1, r1, u2, v2, r2 = d[3 * e : 3 * e + 6]
        c = np.linalg.solve(V, [v1, r1, v2, r2])
        du = (u2 - u1) / Le
        dv = c[1] + 2 * c[2] * x + 3 * c[3] * x**2
        ddv = 2 * c[2] + 6 * c[3] * x
        if membrane == "pointwise":
            eps = du + 0.5 * dv**2
            total += w @ (0.5 * EA * eps**2 + 0.5 * EI * ddv**2)
            extra += w @ (0.5 * EA * (du * dv**2 + 0.25 * dv**4))
        else:
            mean = w @ (0.5 * dv**2) / Le
            total += 0.5 * EA * Le * (du + mean) ** 2 + w @ (0.5 * EI * ddv**2)
            extra += EA * Le * (du * mean + 0.5 * mean**2)
    return total, extra


@pytest.mark.parametrize("membrane", ["element", "pointwise"])
@pytest.mark.parametrize(
    "mass, spec", [("consistent", "Nodal"), ("lumped", "Nodal"), ("lumped", "3N1C(9x)")]
)
def test_energy_equals_independent_quadrature(mass, spec, membrane):
    """energy(q) + q.K.q/2 = int EA/2 (u' + v'^2/2)^2 + EI/2 v''^2, to 1e-8
    (the membrane strain pointwise or its element mean)."""
    ms = mode_set(rod(8, mass), spec)
    vk = VonKarman(ms, membrane=membrane)
    q = smooth_state(ms, np.random.default_rng(7))
    total, extra = von_karman_energy_simpson(ms.beam, ms.Psi @ q, membrane=membrane)
    assert abs(extra) > 0.01 * total  # the nonlinear part matters at this state
    assert vk.energy(q) == pytest.approx(extra, rel=1e-8)
    assert vk.energy(q) + 0.5 * q @ ms.K @ q == pytest.approx(total, rel=1e-8)


# ---------------------------------------------------------------------------
# 3. Euler buckling
# ---------------------------------------------------------------------------
def critical_load(elements: int, mass: str) -> tuple[float, object, np.ndarray]:
    """Lowest P with K + tangent(u = -P x / EA) singular on the bending DOFs [N].

    At v = 0 the tangent is linear in the pre-strain, tangent(q0(P)) =
    P tangent(q0(1 N)), so P_cr is the lowest eigenvalue of (K_bb, -T1_bb).
    """
    ms = mode_set(rod(elements, mass), "Nodal")
    vk = VonKarman(ms)
    bend = nodal_dofs(ms) % 3 != 0
    T1 = vk.tangent(prestrain(ms, -1.0 / EA))
    Kbb, Gbb = ms.K[np.ix_(bend, bend)], -T1[np.ix_(bend, bend)]
    P = sla.eigh(Kbb, Gbb, eigvals_only=True, subset_by_index=[0, 0])[0]
    return float(P), vk, bend


@pytest.mark.parametrize("mass", ["lumped", "consistent"])
def test_euler_buckling_load(mass):
    """Pinned-pinned column: K + tangent singular at P = pi^2 EI / L^2.

    Closed form: Timoshenko & Gere (1961) eq. 2-3, 1695.76 N for the rod. With
    16 elements measured: P_FE / P_cr - 1 = 2.08e-6 (lumped: rotations
    condensed, a Ritz upper bound) and 2.06e-6 (consistent: plain Hermite
    FE); both converge as h^4 (fitted slope 4.0 on 8, 16, 32 elements).
    """
    P16, vk, bend = critical_load(16, mass)
    ms = mode_set(rod(16, mass), "Nodal")
    assert 0.0 < P16 / P_EULER - 1.0 < 5e-6  # within ~1e-4 (brief); measured 2.1e-6

    # singular at P_FE, positive definite just below, one negative pivot above
    def bending_eigs(P):
        Kt = ms.K + vk.tangent(prestrain(ms, -P / EA))
        return np.linalg.eigvalsh(Kt[np.ix_(bend, bend)])

    scale = np.linalg.eigvalsh(ms.K[np.ix_(bend, bend)])[0]
    assert abs(bending_eigs(P16)[0]) < 1e-8 * scale
    assert bending_eigs(0.99 * P16)[0] > 0.009 * scale
    lo = bending_eigs(1.01 * P16)
    assert lo[0] < 0.0 < lo[1]

    # convergence rate under refinement: fitted slope of log(err) vs log(h)
    n = np.array([8, 16, 32])
    err = np.array([critical_load(k, mass)[0] / P_EULER - 1.0 for k in n])
    slope = np.polyfit(np.log(1.0 / n), np.log(err), 1)[0]
    assert slope == pytest.approx(4.0, abs=0.15)


# ---------------------------------------------------------------------------
# 4. tension raises the bending frequency
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("mass, tol", [("lumped", 1e-5), ("consistent", 5e-6)])
def test_tension_raises_first_bending_frequency(mass, tol):
    """Pinned-pinned beam under tension T:
    w1^2 = (pi/L)^4 EI/(rho A) + (pi/L)^2 T/(rho A)  (Blevins 1979, sec. 8.6,
    exact for the continuous beam). T = P_Euler doubles w1^2. Measured with
    16 elements: relative error of w1^2 -3.1e-6 (lumped), +1.0e-6
    (consistent); of the tension shift alone -4.2e-6 and 2e-9.
    """
    ms = mode_set(rod(16, mass), "Nodal")
    vk = VonKarman(ms)
    T = P_EULER
    q0 = prestrain(ms, T / EA)
    lam = sla.eigh(ms.K + vk.tangent(q0), ms.M, eigvals_only=True, subset_by_index=[0, 0])[0]
    lam0 = sla.eigh(ms.K, ms.M, eigvals_only=True, subset_by_index=[0, 0])[0]
    k = np.pi / L
    exact = k**4 * EI / RHO_A + k**2 * T / RHO_A  # [rad^2/s^2]
    assert lam / exact - 1.0 == pytest.approx(0.0, abs=tol)
    assert (lam - lam0) / (k**2 * T / RHO_A) - 1.0 == pytest.approx(0.0, abs=tol)


# ---------------------------------------------------------------------------
# 5. foreshortening
# ---------------------------------------------------------------------------
def relax_axial(ms, vk, q, free):
    """Newton on the coordinates ``free`` (bool mask) for K q + force(q) = 0 there."""
    q = q.copy()
    for _ in range(10):
        r = (ms.K @ q + vk.force(q))[free]
        Kt = (ms.K + vk.tangent(q))[np.ix_(free, free)]
        step = np.linalg.solve(Kt, -r)
        q[free] += step
        if np.abs(step).max() <= 1e-14 * np.abs(q[free]).max():
            break
    return q


def test_foreshortening_of_bent_beam():
    """Bending v = a sin(pi x / L), axial DOFs at zero axial force: the free
    end moves by -pi^2 a^2 / (4 L), i.e. -1/2 int v'^2 (N = 0 gives
    u' = -v'^2/2; Timoshenko & Gere 1961, sec. 2.7, the shortening of the
    chord). Exact for the von Karman strain (no O(a^4) term); the FE value
    is -1/2 int v_h'^2 of the Hermite interpolant v_h of the sine: measured
    relative error -4.12e-6 with 16 consistent elements, -2.58e-7 with 32
    (h^4). a = L/100 (3.048 mm): end shift -7.5e-5 m.
    """
    err = {n: foreshortening_error(n) for n in (16, 32)}
    assert -1e-5 < err[16] < 0.0
    assert np.log2(err[16] / err[32]) == pytest.approx(4.0, abs=0.1)


def foreshortening_error(elements: int) -> float:
    """End shift / (-pi^2 a^2 / 4L) - 1 for v = a sin(pi x/L), a = L/100."""
    ms = mode_set(rod(elements, "consistent"), "Nodal")
    vk = VonKarman(ms)
    dofs = nodal_dofs(ms)
    x = ms.beam.x[dofs // 3]
    a = L / 100
    q = np.zeros(ms.size)
    q[dofs % 3 == 1] = a * np.sin(np.pi * x[dofs % 3 == 1] / L)
    q[dofs % 3 == 2] = a * np.pi / L * np.cos(np.pi * x[dofs % 3 == 2] / L)
    axial = dofs % 3 == 0
    q = relax_axial(ms, vk, q, axial)
    assert np.abs((ms.K @ q + vk.force(q))[axial]).max() < 1e-9 * np.abs(vk.force(q)).max()
    end = q[dofs == ms.beam.dof(f"{ms.beam.n_nodes}x")][0]
    # zero axial force: N vanishes in the mean of every element
    N = vk.axial_force(q).reshape(ms.beam.elements, -1)
    assert np.abs(N @ stiffening.GAUSS_W).max() < 1e-9 * EA * (np.pi * a / L) ** 2
    return end / (-(np.pi**2) * a**2 / (4 * L)) - 1.0


@pytest.mark.parametrize("spec", ["1N1C(17x)", "1N1A(17x)"])
def test_foreshortening_with_one_axial_static_mode(spec):
    """A modal set with one uniform-stretch mode (unit axial displacement or
    force at the free end node 17) shortens by exactly -1/2 int v'^2 of its
    bending shape, the same as the Nodal set given that bending shape (one
    axial shape: N is constant, zero in the mean of the whole body)."""
    beam = rod(16)
    ms = mode_set(beam, spec)
    vk = VonKarman(ms)
    ax = np.array([lab != "N1" for lab in ms.labels])
    a = L / 100
    q = np.zeros(ms.size)
    q[~ax] = a / np.abs(ms.Psi[1::3, 0]).max()  # mid-span deflection a
    q = relax_axial(ms, vk, q, ax)
    end = (ms.Psi @ q)[beam.dof("17x")]
    # the Nodal set on the same beam, same bending shape, axial DOFs relaxed
    nodal = mode_set(beam, "Nodal")
    vkn = VonKarman(nodal)
    qn = np.linalg.lstsq(nodal.Psi, ms.Psi[:, ~ax] @ q[~ax], rcond=None)[0]
    axn = nodal_dofs(nodal) % 3 == 0
    qn[axn] = 0.0
    qn = relax_axial(nodal, vkn, qn, axn)
    end_nodal = (nodal.Psi @ qn)[beam.dof("17x")]
    assert end == pytest.approx(end_nodal, rel=1e-9)
    # and the closed form, the normal mode being nearly the sine (measured -4.2e-6)
    assert end == pytest.approx(-(np.pi**2) * a**2 / (4 * L), rel=1e-4)


# ---------------------------------------------------------------------------
# 6. the modal projection
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("spec", ["3N1C(17x)", "2N2C(9y,17x)", "Nodal"])
def test_modal_force_is_projection_of_nodal_force(spec):
    """force_modal(q) = C^T force_nodal(C q) with Psi_modal = Psi_nodal C.

    Every mode of a lumped beam leaves the massless rotations statically
    condensed, so it lies in the span of the Nodal set; the von Karman energy
    is evaluated on d = Psi q either way, so the Ritz projection must agree
    to round-off (tolerance 1e-11 relative).
    """
    beam = rod(16)
    modal, nodal = mode_set(beam, spec), mode_set(beam, "Nodal")
    C = np.linalg.lstsq(nodal.Psi, modal.Psi, rcond=None)[0]
    assert rel(nodal.Psi @ C, modal.Psi) < 1e-12
    vm, vn = VonKarman(modal), VonKarman(nodal)
    q = smooth_state(modal, np.random.default_rng(3))
    assert rel(vm.force(q), C.T @ vn.force(C @ q)) < 1e-11
    assert rel(vm.tangent(q), C.T @ vn.tangent(C @ q) @ C) < 1e-11
    assert vm.energy(q) == pytest.approx(vn.energy(C @ q), rel=1e-11)


# ---------------------------------------------------------------------------
# 7. many states at once; storage paths
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("elements, spec", [(4, "1N1C(5x)"), (16, "Nodal"), (64, "Nodal")])
def test_many_equals_per_row(elements, spec):
    """force_many / energy_many = the per-row calls, to 1e-12 relative."""
    ms = nodal_set(elements) if elements == 64 else mode_set(rod(elements), spec)
    vk = VonKarman(ms)
    rng = np.random.default_rng(11)
    QF = np.array([smooth_state(ms, rng) for _ in range(6)])
    F = vk.force_many(QF)
    U = vk.energy_many(QF)
    assert F.shape == QF.shape and U.shape == (6,)
    for t in range(6):
        assert rel(F[t], vk.force(QF[t])) < 1e-12
        assert U[t] == pytest.approx(vk.energy(QF[t]), rel=1e-12)


@pytest.mark.parametrize("membrane", ["element", "pointwise"])
@pytest.mark.parametrize("elements, spec", [(16, "Nodal"), (8, "3N1C(9x)"), (64, "Nodal")])
def test_element_evaluation_equals_projected_slopes(elements, spec, membrane):
    """flexdae evaluates the energy element by element on d = Psi q; the oracle
    (tests/oracle.py, the former implementation) through the projected slope
    matrices Du = B_u Psi, Dv = B_v Psi. The same integrals summed in another
    order: energy, force and tangent agree to round-off (1e-11)."""
    from tests.oracle import OracleVonKarman

    ms = nodal_set(elements) if elements == 64 else mode_set(rod(elements), spec)
    vk, ref = VonKarman(ms, membrane=membrane), OracleVonKarman(ms, membrane=membrane)
    q = smooth_state(ms, np.random.default_rng(5))
    assert rel(vk.force(q), ref.force(q)) < 1e-11
    assert rel(vk.tangent(q), ref.tangent(q)) < 1e-11
    assert vk.energy(q) == pytest.approx(ref.energy(q), rel=1e-11)


# ---------------------------------------------------------------------------
# which mode sets stiffen
# ---------------------------------------------------------------------------
def first_bending_shift(ms, T):
    """(w1^2 under end tension T) - (w1^2 unloaded) [rad^2/s^2] of a set.

    The tension comes from a static solve: force T at the free end node's x
    (generalised force Psi^T e T), Newton on K q + force(q) = f.
    """
    vk = VonKarman(ms)
    f = T * ms.Psi[ms.beam.dof(f"{ms.beam.n_nodes}x")]
    q = np.zeros(ms.size)
    for _ in range(20):
        step = np.linalg.solve(ms.K + vk.tangent(q), f - ms.K @ q - vk.force(q))
        q += step
        if np.abs(step).max() <= 1e-13 * max(np.abs(q).max(), 1e-300):
            break
    lam = sla.eigh(ms.K + vk.tangent(q), ms.M, eigvals_only=True)[0]
    lam0 = sla.eigh(ms.K, ms.M, eigvals_only=True)[0]
    return lam - lam0


@pytest.mark.parametrize(
    "spec", ["1N1C(9x)", "1N2C(5y,9x)", "1N1A(9x)", "1N1A(9x)1C(3y)", "2N1RC(9x)"]
)
def test_static_axial_mode_carries_end_tension_exactly(spec):
    """Simply supported, 8 elements, end tension T = P_Euler / 2: a set with a
    constraint or attachment mode at the free end's x (node 9) raises w1^2
    exactly as the Nodal set does (that mode is u = x/L, so N = T, and the
    first normal mode is the exact shape under any uniform N: the FE sine).
    Measured agreement 4e-12; tolerance 1e-9.
    """
    beam = rod(8)
    T = 0.5 * P_EULER
    shift = first_bending_shift(mode_set(beam, spec), T)
    shift_nodal = first_bending_shift(mode_set(beam, "Nodal"), T)
    assert shift == pytest.approx(shift_nodal, rel=1e-9)
    assert shift == pytest.approx((np.pi / L) ** 2 * T / RHO_A, rel=1e-4)  # test 4's form


@pytest.mark.parametrize("spec, tol", [("1N1C(9x)", 2e-3), ("1N1A(9x)", 2e-3), ("2N1C(9x)", 2e-4)])
def test_cantilever_static_axial_mode_stiffens(spec, tol):
    """Cantilever (node 1 x, y, r held), 8 elements, tip tension T: the set's
    w1^2 shift equals the Nodal set's to first order in T (the unstressed
    first mode is the Rayleigh-Ritz shape; the tension bends it, which only
    the second order sees). T = P_Euler / 200, 2 % of the cantilever's
    buckling load P_Euler / 4: measured 1.26e-3 (1N1C, 1N1A) and 6.1e-5
    (2N1C, the second mode absorbs most of the change of shape); at
    T = P_Euler / 2 the 1N1C error grows to 11 %.
    """
    beam = rod(8)
    T = 0.005 * P_EULER
    shift = first_bending_shift(mode_set(beam, spec, reference="cantilever"), T)
    shift_nodal = first_bending_shift(mode_set(beam, "Nodal", reference="cantilever"), T)
    assert shift > 0.0
    assert shift / shift_nodal - 1.0 == pytest.approx(0.0, abs=tol)


def test_first_axial_normal_mode_carries_end_tension_roughly():
    """Normal modes up to the first axial one ("6N" on 16 simply supported
    elements: 5 bending + the first axial, the 6th mode at 4143 Hz; the
    quarter-wave closed form is 4144 Hz) carry an end load through the
    quarter-wave shape u ~ sin(pi x / 2L) only: the static solve gives
    u' = (T/EA)(4/pi) cos(pi x / 2L), so the w1^2 shift is
    (4/pi) int cos(pi x/2L) cos^2(pi x/L) / int cos^2(pi x/L) = 112/(15 pi^2)
    = 0.7565 of the uniform-tension one (derived here for the continuous
    beam; measured 0.7577 on 16 elements at T = P_Euler / 200). More axial
    normal modes do not fix it quickly ("12N", two axial modes: 0.733).
    """
    beam = rod(16)
    T = 0.005 * P_EULER
    ms = mode_set(beam, "6N")
    axial = [np.abs(ms.Psi[0::3, j]).max() > np.abs(ms.Psi[1::3, j]).max() for j in range(6)]
    assert axial == [False] * 5 + [True]
    ratio = first_bending_shift(ms, T) / ((np.pi / L) ** 2 * T / RHO_A)
    assert ratio == pytest.approx(112 / (15 * np.pi**2), rel=5e-3)


@pytest.mark.parametrize("spec", ["1N", "1N1C", "2N1A"])
def test_sets_without_axial_shape_do_not_stiffen(spec):
    """No axial shape (the static modes at the default DOF 2y): u' = 0, the end
    tension never reaches the elastic coordinates and w1 does not move."""
    ms = mode_set(rod(4), spec)
    vk = VonKarman(ms)
    assert not vk.has_axial
    assert abs(first_bending_shift(ms, 0.5 * P_EULER)) < 1e-12 * ms.frequencies[0] ** 2


def membrane_energy_ratio(ms, q, axial, membrane="pointwise") -> float:
    """Energy beyond the linear bending one after relaxing ``axial``, over
    EA a^4 (pi/L)^4 L / 64 (a = L/100 the mid-span deflection)."""
    vk = VonKarman(ms, membrane=membrane)
    if axial.any():
        q = relax_axial(ms, vk, q, axial)
    qb = np.where(axial, 0.0, q)
    U = vk.energy(q) + 0.5 * q @ ms.K @ q - 0.5 * qb @ ms.K @ qb
    a, k = L / 100, np.pi / L
    return U / (EA * a**4 * k**4 * L / 64)


@pytest.mark.parametrize("spec, expected", [("1N", 3.0), ("1N1C(17x)", 1.0), ("Nodal", None)])
def test_spurious_membrane_energy_of_a_bent_beam(spec, expected):
    """Bending v = a sin(pi x/L) of the simply supported beam, axial shapes
    relaxed: the exact von Karman energy beyond bending is 0 (the free end
    lets u' = -v'^2/2). A basis that cannot follow v'^2/2 keeps a spurious
    membrane energy EA/2 int (eps - its best fit)^2, closed forms derived
    here with v'^2/2 = a^2 k^2 (1 + cos 2kx)/4, k = pi/L:

    - no axial shape ("1N"): EA/8 int v'^4 = 3 EA a^4 k^4 L / 64;
    - one uniform-stretch mode ("1N1C(17x)"): the variance of v'^2/2 stays,
      EA a^4 k^4 L / 64;
    - "Nodal" (u' constant per element): the variance of cos 2kx within each
      element, (kh)^2/3 EA a^4 k^4 L / 64 (h = L/n, to O(h^4)): membrane
      locking of the linear-u, cubic-v element.

    Measured on 16 (modal) and 32 (Nodal) elements: 2.99998, 0.99999, and
    0.99839 of (pi/32)^2/3. Relative to the bending energy EI a^2 k^4 L/4
    these are (the value) x a^2 / (16 r^2), r^2 = I/A.
    """
    if spec == "Nodal":
        ms = mode_set(rod(32), "Nodal")
        dofs = nodal_dofs(ms)
        q = np.where(dofs % 3 == 1, L / 100 * np.sin(np.pi * ms.beam.x[dofs // 3] / L), 0.0)
        axial = dofs % 3 == 0
        expected = (np.pi / 32) ** 2 / 3
    else:
        ms = mode_set(rod(16), spec)
        q = np.zeros(ms.size)
        q[0] = L / 100 / np.abs(ms.Psi[1::3, 0]).max()
        axial = np.array([lab != "N1" for lab in ms.labels])
    assert membrane_energy_ratio(ms, q, axial) == pytest.approx(expected, rel=2e-3)


def bent_state(spec, elements=16):
    """(mode set, q, axial mask) of v = a sin(pi x/L), a = L/100, as in the test above."""
    ms = mode_set(rod(elements), spec)
    if spec == "Nodal":
        dofs = nodal_dofs(ms)
        q = np.where(dofs % 3 == 1, L / 100 * np.sin(np.pi * ms.beam.x[dofs // 3] / L), 0.0)
        return ms, q, dofs % 3 == 0
    q = np.zeros(ms.size)
    q[0] = L / 100 / np.abs(ms.Psi[1::3, 0]).max()
    return ms, q, np.array([lab != "N1" for lab in ms.labels])


@pytest.mark.parametrize("spec", ["Nodal", "1N1F", "1N1C(17x)1F"])
def test_element_mean_membrane_does_not_lock(spec):
    """membrane="element" (the default): with the axial DOFs free (Nodal) or
    the foreshortening shape of N1 in the basis (F, modes.py), every element's
    mean membrane strain can vanish, so the energy beyond bending relaxes to 0
    as it does for the exact beam (measured ~1e-13 of the locked scale),
    where the pointwise integral keeps (pi h/L)^2/3 of it (Nodal, test above)
    or the full variance of v'^2/2 (one uniform-stretch mode)."""
    ms, q, axial = bent_state(spec)
    assert abs(membrane_energy_ratio(ms, q, axial, membrane="element")) < 1e-8
    if spec == "Nodal":
        locked = membrane_energy_ratio(ms, q, axial, membrane="pointwise")
        assert locked == pytest.approx((np.pi / 16) ** 2 / 3, rel=2e-2)


def test_element_mean_membrane_locks_without_axial_freedom():
    """One uniform-stretch mode: element means of v'^2/2 still vary along the
    beam; their variance stays (between the pointwise value 1 and 0)."""
    ms, q, axial = bent_state("1N1C(17x)")
    ratio = membrane_energy_ratio(ms, q, axial, membrane="element")
    assert 0.9 < ratio < 1.0


def test_unknown_membrane_is_rejected():
    with pytest.raises(InputError, match="membrane"):
        VonKarman(mode_set(rod(4), "Nodal"), membrane="average")


# ---------------------------------------------------------------------------
# interface
# ---------------------------------------------------------------------------
def test_rejects_a_non_mode_set():
    with pytest.raises(InputError, match="ModeSet"):
        VonKarman(rod(4))


def test_flexible_body_hook():
    """FlexibleBody(geometric_stiffening=True) carries the VonKarman of its set."""
    ms = mode_set(rod(4), "1N1C(5x)")
    body = FlexibleBody("rod", ms, geometric_stiffening=True)
    assert isinstance(body.stiffening, VonKarman)
    q = smooth_state(ms, np.random.default_rng(1))
    assert rel(body.stiffening.force(q), VonKarman(ms).force(q)) == 0.0
