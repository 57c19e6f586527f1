"""The paper's rod as a mesh body: a plane-stress strip against beam theory (issue 13).

The paper's rod (``tests/models.py``) (L = 0.3048 m, solid circle d = 6.35 mm, m =
7.562e-2 kg, E = 2e11 Pa) becomes the strip of the same EA, EI and mass per length:
height h = sqrt(12 I / A) = d sqrt(3)/2 = 5.4993 mm, thickness t = A / h =
pi d / (2 sqrt(3)) = 5.7588 mm, density m / (L h t); plane stress, nu = 0.3, biquadratic
cells (quad9). RBE3 points A and B on the end edges (at (0, 0) and (L, 0)) carry the
paper's simply supported reference conditions A.x, A.y, B.y.

RBE3 weights. Every coupling here has Simpson weights 1, 4, 2, ..., 4, 1 over the
2 ny + 1 equally spaced nodes of its section: for quadratic edges they are the consistent
nodal forces of a uniform traction, and the point's displacement is the section average.
The default equal weights put equal nodal forces on the edge, which is not a uniform
traction on quadratic cells: at the supports that lowers the first axial mode by 7.3e-4
at 80 x 4 (first order in the cell size; test_strip_bending_frequencies...), and at the
load and mid-span points the node average differs from the section average by O(1/ny) of
the Poisson variation of v over the depth (1.1e-5 of the invariants below at 80 x 4,
halving with ny; measured).

Shear coefficient. Cowper's kappa = 10 (1 + nu) / (12 + 11 nu) = 0.8497 is the *2D*
value: with the section-mean deflection W = (1/A) int v dA and rotation
phi = -(1/I) int u y dA, the exact plane-stress cantilever solution (Timoshenko and
Goodier, Theory of Elasticity, sec. 21) has the mean shear strain
W' - phi = (2/5 - nu / (30 (1 + nu))) V c^2 / (G I), c = h/2, i.e. V / (kappa G A) with
exactly this kappa (Cowper 1966): the Poisson strain eps_yy = -nu sigma_xx / E makes v
vary over the depth. kappa = 5/6 (nu = 0 in it) is the energy-equivalent value of the
parabolic shear stress alone. The statics below use the 2D value, exact for a
section-average deflection, which is what the Simpson-weighted RBE3 points measure.

For the frequencies the exact plane-stress reference is the Rayleigh-Lamb flexural
branch at wavenumber k = n pi / L: the strip with v = 0 and sigma_xx = 0 on its end
sections is separable (v ~ sin(k x)), so its frequencies are the roots of the
antisymmetric Rayleigh-Lamb equation with the plane-stress longitudinal speed. At long
waves it lowers the Euler-Bernoulli frequency by (k h)^2 (17 + 10 nu) / 120, Timoshenko
(kappa_2D, rotary inertia) by (k h)^2 (17 + 11 nu) / 120: the beam overestimates the
correction by nu / (17 + 10 nu) = 1.5 % (5/6: 2.9 %), the Poisson effect the beam's
kinematics do not have (a dynamic kappa = 10 (1 + nu) / (12 + 10 nu) would match it).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as sla
from scipy.optimize import brentq

from flexdae.fem.beam import Beam, Material, Section
from flexdae.fem.coupling import CoupledModel, Coupling
from flexdae.fem.plane import PlaneElastic
from flexdae.fem.strip import strip_mesh
from flexdae.modes.sets import mode_set
from tests.models import ROD_DIAMETER, ROD_LENGTH, ROD_MASS, YOUNGS_MODULUS

L, D, MASS = ROD_LENGTH, ROD_DIAMETER, ROD_MASS
E = YOUNGS_MODULUS
NU = 0.3
A = np.pi * D**2 / 4
I = np.pi * D**4 / 64
H = np.sqrt(12 * I / A)  # d sqrt(3)/2 = 5.4993 mm
THICK = A / H  # pi d / (2 sqrt(3)) = 5.7588 mm
RHO = MASS / (L * H * THICK)  # = MASS / (L A): the rod's mass per length
G = E / (2 * (1 + NU))
KAPPA_2D = 10 * (1 + NU) / (12 + 11 * NU)
REFERENCE = ["A.x", "A.y", "B.y"]
STRIP = Material(E, RHO, poissons_ratio=NU)


def simpson(n_nodes: int) -> np.ndarray:
    """Composite Simpson weights 1, 4, 2, 4, ..., 4, 1 of n_nodes (odd) equally spaced nodes."""
    w = np.ones(n_nodes)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    return w


def strip_model(nx: int, ny: int, end_weights: str = "simpson") -> CoupledModel:
    """quad9 nx x ny strip; RBE3 A, B on the end edges, "load" across x = L/4 and "M"
    across x = L/2, with Simpson weights (section averages; ``end_weights="uniform"``: A
    and B with the default equal weights)."""
    mesh = strip_mesh(L, H, nx, ny, cell="quad", order=2)
    fe = PlaneElastic(mesh, STRIP, THICK, plane="stress")
    w = simpson(2 * ny + 1)
    w_end = w if end_weights == "simpson" else None
    load = mesh.nodes_on_segment((L / 4, -H / 2), (L / 4, H / 2))
    assert load.size == 2 * ny + 1
    return CoupledModel(
        fe,
        [
            Coupling("A", "left", point=(0.0, 0.0), weights=w_end),
            Coupling("B", "right", point=(L, 0.0), weights=w_end),
            Coupling("load", load, weights=w),
            Coupling("M", "mid", weights=w),
        ],
    )


@pytest.fixture(scope="module")
def strip80():
    return strip_model(80, 4)


@pytest.fixture(scope="module")
def beam():
    """The paper's rod, 16 Euler-Bernoulli elements, consistent mass (load node 5, mid 9)."""
    return Beam(L, 16, Section.circle(D), Material(E, RHO), mass="consistent")


# -- closed-form references ----------------------------------------------------------


def euler_bernoulli(n: int) -> float:
    """Simply supported Euler-Bernoulli beam, w_n = (n pi / L)^2 sqrt(E I / (rho A)) [rad/s]."""
    return (n * np.pi / L) ** 2 * np.sqrt(E * I / (RHO * A))


def timoshenko(n: int, kappa: float) -> float:
    """Simply supported Timoshenko beam (shear kappa G A, rotary inertia rho I): the lower
    root w^2 of E I k^4 - (rho A + rho I k^2 (1 + E / (kappa G))) w^2
    + rho^2 I / (kappa G) w^4 = 0, k = n pi / L (Timoshenko 1921; w = sin kx)."""
    k = n * np.pi / L
    c2 = RHO**2 * I / (kappa * G)
    c1 = -(RHO * A + RHO * I * k**2 * (1 + E / (kappa * G)))
    c0 = E * I * k**4
    w2 = 2 * c0 / (-c1 + np.sqrt(c1**2 - 4 * c2 * c0))  # the lower root, stable as c2 -> 0
    return float(np.sqrt(w2))


def rayleigh_lamb(n: int) -> float:
    """Exact plane-stress simply supported strip: the flexural root of the antisymmetric
    Rayleigh-Lamb equation (Graff, Wave Motion in Elastic Solids, 1975, ch. 8) at k = n pi / L,
    4 k^2 q^2 S(q) C(p) + (q^2 - k^2)^2 S(p) C(q) = 0 with S(x) = sin(x b)/x, C(x) = cos(x b),
    b = h/2, p^2 = w^2/c_l^2 - k^2, q^2 = w^2/c_t^2 - k^2, c_l^2 = E/(rho (1 - nu^2))
    (plane stress), c_t^2 = G/rho [rad/s]."""
    k, b = n * np.pi / L, H / 2
    cl2, ct2 = E / (RHO * (1 - NU**2)), G / RHO

    def S(x):
        return b * np.sinc(x * b / np.pi)

    def f(w):
        p = np.sqrt(complex(w**2 / cl2 - k**2))
        q = np.sqrt(complex(w**2 / ct2 - k**2))
        return (
            4 * k**2 * q**2 * S(q) * np.cos(p * b) + (q**2 - k**2) ** 2 * S(p) * np.cos(q * b)
        ).real

    w_eb = euler_bernoulli(n)
    grid = np.linspace(0.98 * w_eb, 1.0001 * w_eb, 200)  # the root lies < 1 % below w_eb
    vals = np.array([f(w) for w in grid])
    j = np.flatnonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))
    assert j.size == 1
    return brentq(f, grid[j[0]], grid[j[0] + 1], xtol=1e-13 * w_eb)


def timoshenko_static(x, a: float, shear: bool = True):
    """Simply supported beam, unit transverse load at x = a: deflection v(x) [m/N] (Euler-
    Bernoulli plus the shear part M(x) / (kappa G A)) and section rotation psi = v_b'(x)."""
    x, b = np.asarray(x, dtype=float), L - a
    left = x <= a
    v = np.where(
        left,
        b * x * (L**2 - b**2 - x**2),
        a * (L - x) * (2 * L * x - x**2 - a**2),
    ) / (6 * E * I * L)
    psi = np.where(
        left,
        b * (L**2 - b**2 - 3 * x**2),
        a * (2 * (L - x) ** 2 - (2 * L * x - x**2 - a**2)),
    ) / (6 * E * I * L)
    if shear:
        v = v + np.where(left, b * x, a * (L - x)) / (L * KAPPA_2D * G * A)
    return v, psi


def static_shape_integrals(a: float, shear: bool):
    """Of the deflection under a load at a, scaled to v(L/2) = 1: v(a), rho A int v dx,
    rho A int x v dx and rho A int v^2 dx + rho I int psi^2 dx (the rotary term only with
    shear, i.e. for the strip). 8-point Gauss on [0, a] and [a, L]: exact (degree <= 6)."""
    g, w = np.polynomial.legendre.leggauss(8)
    total = np.zeros(4)
    v_mid = timoshenko_static(L / 2, a, shear)[0]
    for lo, hi in ((0.0, a), (a, L)):
        x = 0.5 * (hi - lo) * g + 0.5 * (hi + lo)
        v, psi = timoshenko_static(x, a, shear)
        v, psi = v / v_mid, psi / v_mid
        f = [v, x * v, v**2, psi**2]
        total += 0.5 * (hi - lo) * np.array([w @ fi for fi in f])
    v_a = timoshenko_static(a, a, shear)[0] / v_mid
    rotary = RHO * I * total[3] if shear else 0.0
    return v_a, RHO * A * total[0], RHO * A * total[1], RHO * A * total[2] + rotary


def test_references_are_consistent():
    """The references among themselves, before any FE: the equivalent strip's section
    (h = d sqrt(3)/2 = 5.4993 mm, t = pi d/(2 sqrt(3)) = 5.7588 mm, rho = 7834 kg/m^3),
    Timoshenko's and Rayleigh-Lamb's corrections to Euler-Bernoulli for n = 1, 2, 3
    (-5.429e-4, -2.165e-3, -4.847e-3 and -5.349e-4, -2.133e-3, -4.776e-3), whose ratio is
    the long-wave (17 + 10 nu) / (17 + 11 nu) = 0.98522 (module docstring; to 1e-4: higher
    orders in k h), and the split of the Timoshenko correction into rotary inertia
    (kappa -> infinity: 1 / (1 + E / (kappa G)) = 0.246 of it at long waves, 0.247..0.248
    for n = 2, 3) and shear."""
    assert H == pytest.approx(D * np.sqrt(3) / 2, rel=1e-14)
    assert THICK == pytest.approx(np.pi * D / (2 * np.sqrt(3)), rel=1e-14)
    assert RHO == pytest.approx(7834.0, abs=0.1)
    assert RHO * H * THICK == pytest.approx(MASS / L, rel=1e-14)
    corrections = [(-5.429e-4, -5.349e-4), (-2.165e-3, -2.133e-3), (-4.847e-3, -4.776e-3)]
    for n, (dt, dl) in enumerate(corrections):
        w_eb = euler_bernoulli(n + 1)
        d_t, d_l = timoshenko(n + 1, KAPPA_2D) / w_eb - 1, rayleigh_lamb(n + 1) / w_eb - 1
        assert d_t == pytest.approx(dt, rel=3e-4) and d_l == pytest.approx(dl, rel=3e-4)
        assert d_l / d_t == pytest.approx((17 + 10 * NU) / (17 + 11 * NU), abs=1e-4)
        rotary = timoshenko(n + 1, 1e12) / w_eb - 1
        assert rotary / d_t == pytest.approx(1 / (1 + E / (KAPPA_2D * G)), rel=1e-2)  # 0.246


# -- frequencies ---------------------------------------------------------------------


def shapes(model: CoupledModel, ms):
    """Per mode: the share of its kinetic energy (M-norm) in y, and the half-waves of the
    centre line (sign changes of v at the y = 0 nodes, ends excluded, plus one)."""
    fe = model.fe
    U = model.T @ ms.Psi
    M = fe.mass_matrix()
    Myy = M[1::2][:, 1::2]
    y_share = np.einsum("ij,ij->j", U[1::2], Myy @ U[1::2]) / np.einsum("ij,ij->j", U, M @ U)
    pts = fe.mesh.points
    line = np.flatnonzero(np.abs(pts[:, 1]) < 1e-12)
    line = line[np.argsort(pts[line, 0])][1:-1]
    v = U[2 * line + 1]
    v = np.where(np.abs(v) > 1e-6 * np.abs(v).max(axis=0), v, 0.0)
    half_waves = [np.count_nonzero(np.diff(np.sign(c[c != 0]))) + 1 for c in v.T]
    return y_share, np.array(half_waves)


def ideal_supports(model: CoupledModel, n: int) -> np.ndarray:
    """The strip's lowest n frequencies with the 2D simply supported ends of the
    Rayleigh-Lamb solution: v = 0 at every end node, x held at the left centre node only
    (sigma_xx = 0 on the end sections otherwise) [rad/s]."""
    fe, mesh = model.fe, model.fe.mesh
    left, right = mesh.node_set("left"), mesh.node_set("right")
    held = np.concatenate([2 * left + 1, 2 * right + 1, [2 * left[left.size // 2]]])
    free = np.setdiff1d(np.arange(fe.ndof), held)
    K = fe.stiffness()[free][:, free].tocsc()
    M = fe.mass_matrix()[free][:, free].tocsc()
    lam = sla.eigsh(K, k=n, M=M, sigma=0.0, which="LM", return_eigenvectors=False)
    return np.sqrt(np.sort(lam))


def test_strip_bending_frequencies_against_beam_theories(strip80):
    """First three bending frequencies of mode_set(strip, "6N", reference A.x, A.y, B.y),
    quad9 80 x 4 (2,898 DOFs) and 160 x 8 (10,914).

    Modes by shape: 1..5 are bending (> 99 % of the kinetic energy in y; the x part is the
    sections' rotation, (n pi r / L)^2 = n^2 2.68e-4 of it with r^2 = h^2/12, to 2 % for
    n = 1..3, 1.7 % measured: shear turns the sections by less than v') with n = 1..5
    half-waves; mode 6 is the first axial one (> 99.9 % in x), the fixed-free bar's
    (pi/2) sqrt(E/rho)/L lowered by the lateral inertia of the Poisson contraction (Love),
    nu^2 (k h)^2 / 24 = 3.012e-6 with k = pi/(2L): to 2e-8 (1.5e-10 measured). With the
    default uniform RBE3 weights at A and B instead of Simpson's, the equal nodal forces are
    not a uniform traction on the quadratic end edge and its local deformation lowers that
    axial mode by 1.5e-3, 7.3e-4, 2.9e-4 at 40 x 2, 80 x 4, 160 x 8 (measured; bound at
    80 x 4: 3e-4..1.5e-3).

    Against Euler-Bernoulli the strip is lower by 5.35e-4, 2.14e-3, 4.78e-3 (160 x 8).
    Timoshenko's shear and rotary inertia (kappa_2D; a quarter of it is rotary inertia)
    explain 98.2 % (80 x 4) and 98.6 % (160 x 8) of it (bound 97.5..100 %; Euler-Bernoulli
    alone misses all of it). The rest is the 2D Poisson effect: against the exact plane-stress
    strip (Rayleigh-Lamb, 1.48 % below Timoshenko's correction; kappa = 5/6: 2.9 %) the FE
    strip is within 0.36 % (80 x 4) and 0.09 % (160 x 8) of the Timoshenko correction
    (|dw/w| <= 1.7e-5; bound 0.5 %, a third of the Poisson term). What is left at 160 x 8:
    discretisation, 0.03 % (the same mesh with the Rayleigh-Lamb supports, every end node
    held in y, against Rayleigh-Lamb; 0.44 % at 80 x 4: h^4, x15 per halving; bound 0.1 %),
    and the RBE3 ends, which hold the end sections in y only on average and let them warp:
    0.12 % of the correction (6.4e-7, 2.5e-6, 5.7e-6 relative) more flexible than those
    supports (bound 0..0.4 %). Refining 80 x 4 -> 160 x 8 moves the frequencies by 0.44 % of
    the correction (bound 0.6 %).
    """
    w_eb = np.array([euler_bernoulli(n) for n in (1, 2, 3)])
    w_t = np.array([timoshenko(n, KAPPA_2D) for n in (1, 2, 3)])
    w_l = np.array([rayleigh_lamb(n) for n in (1, 2, 3)])
    d_t = w_t / w_eb - 1
    axial = 0.5 * np.pi * np.sqrt(E / RHO) / L
    love = NU**2 * (np.pi * H / (2 * L)) ** 2 / 24
    found = {}
    for nx, ny in ((80, 4), (160, 8)):
        model = strip80 if nx == 80 else strip_model(nx, ny)
        ms = mode_set(model, "6N", reference=REFERENCE)
        y_share, half_waves = shapes(model, ms)
        assert np.all(y_share[:5] > 0.99) and y_share[5] < 1e-3
        rot = (np.arange(1, 4) * np.pi * H / L) ** 2 / 12
        np.testing.assert_allclose(1 - y_share[:3], rot, rtol=0.02)
        np.testing.assert_array_equal(half_waves[:5], [1, 2, 3, 4, 5])
        assert ms.frequencies[5] / axial - 1 == pytest.approx(-love, abs=2e-8)
        w = ms.frequencies[np.flatnonzero(y_share > 0.99)[:3]]
        found[nx] = w
        explained = (w / w_eb - 1) / d_t
        assert np.all((0.975 < explained) & (explained < 1.0))  # shear and rotary inertia
        assert np.all(np.abs(w / w_l - 1) < 5e-3 * np.abs(d_t))  # and the 2D Poisson effect
        if nx == 160:
            w_ideal = ideal_supports(model, 3)
            assert np.all(np.abs(w_ideal / w_l - 1) < 1e-3 * np.abs(d_t))
            gap = (w / w_ideal - 1) / np.abs(d_t)
            assert np.all((-4e-3 < gap) & (gap < 0.0))  # RBE3 ends: slightly more flexible
    assert np.all(np.abs(found[160] / found[80] - 1) < 6e-3 * np.abs(d_t))

    uniform = mode_set(strip_model(80, 4, end_weights="uniform"), "6N", reference=REFERENCE)
    assert -1.5e-3 < uniform.frequencies[5] / axial - 1 < -3e-4


# -- the strip's mode set against the beam's ------------------------------------------


def physical(ms, where_load, where_mid, values):
    """Modal coordinates q of the deflection with transverse displacements ``values`` at the
    load point (L/4) and mid-span, in the set's own normalisation (2 shapes, 2 points)."""
    P = np.vstack([ms.point_matrix(where_load)[1][1], ms.point_matrix(where_mid)[1][1]])
    return np.linalg.solve(P, values)


def test_strip_1n1c_against_beam_1n1c(strip80, beam):
    """mode_set(strip, "1N1C(load.y)") against mode_set(beam, "1N1C(5y)"), same body frame.

    Exact: mass m (1e-12), c0 = (m L/2, 0), and J0: the strip's is int rho t (x^2 + y^2) dA
    = m L^2/3 + m h^2/12, the beam's line mass m L^2/3, so J0_strip - J0_beam = m h^2/12 =
    m I/A = m d^2/16 (1.906e-7 kg m^2, 8.1e-5 of J0: the section term of the real rod's
    polar moment, which the line mass lacks) to 1e-9 of it (4.5e-11 measured).

    Normalisation-free: both sets are given the same physical deflection, through the
    transverse displacements at L/4 and L/2, and the invariants compared on its q:
    - the first-mode shape (v(L/4) = sin(pi/4), v(L/2) = 1): C_y q = rho A int sin = 2m/pi,
      b0 q = mL/pi, C_x q = c_sq q = 0; q M_ff q = m/2 for the beam and m/2 (1 + (pi r/L)^2)
      for the strip, r^2 = h^2/12: its rotary inertia rho I int psi^2, 2.68e-4 (all to 1e-5;
      measured <= 4.6e-7 strip, 4.1e-6 beam, whose 16 elements' N1 is not exactly a sine;
      the strip's M_ff over the beam's carries the rotary term to 4.0e-6 of 2.68e-4);
    - the static shape under the load at L/4 (Euler-Bernoulli for the beam, exactly: its
      span holds the cubic Hermite static shape; with the shear term for the strip): rho A
      int v, rho A int x v and rho A int v^2 + rho I int psi^2 by quadrature of the closed
      forms. The beam matches to 1e-10 (3e-14 measured), the strip to 1e-5 (C 4.5e-7, M_ff
      3.9e-7, b0 3.2e-6 measured) where Euler-Bernoulli's shape would be 1.1e-4 (C) and
      5.0e-4 (M_ff) off (b0, weighted by x, only 3.5e-6: it does not tell them apart).
      Uniform RBE3 weights at the load and mid-span points would add O(1/ny) to these
      (module docstring).
    - G = 0 for both: the beam's shapes have no axial part; the strip's bending shapes have u
      odd and v even in y, so int (u_i v_j - v_i u_j) vanishes (bound 1e-9 of M_ff, 3e-14
      measured; c_sq q and C_x q likewise 4e-14).
    The first frequency: strip / beam - 1 = -5.340e-4, Rayleigh-Lamb's correction -5.349e-4
    (bound 1 % of it; 0.16 % at 80 x 4, 0.28 % at 160 x 8). Mid-span flexibility,
    "1A(M.y)" / "1A(9y)": the beam's is L^3/(48 E I) exactly (1e-10; 2e-13 measured), the
    strip's that plus the shear L/(4 kappa G A) (1.0e-3 of it) within 6e-5 (-2.5e-5 at
    80 x 4, -1.9e-5 at 160 x 8, measured: 2.5 % of the shear term, from the RBE3 load and
    support introduction; with kappa = 5/6 the gap would be -4.5e-5).
    """
    s = mode_set(strip80, "1N1C(load.y)", reference=REFERENCE)
    b = mode_set(beam, "1N1C(5y)")
    assert s.labels == ("N1", "RC(load.y)") and b.labels == ("N1", "RC(5y)")
    si, bi = s.invariants, b.invariants
    for inv in (si, bi):
        assert inv.mass == pytest.approx(MASS, rel=1e-12)
        assert inv.c0[0] == pytest.approx(MASS * L / 2, rel=1e-12)
        assert abs(inv.c0[1]) < 1e-14 * MASS * L
    assert bi.J0 == pytest.approx(MASS * L**2 / 3, rel=1e-12)
    assert si.J0 - bi.J0 == pytest.approx(MASS * H**2 / 12, rel=1e-9)
    assert MASS * H**2 / 12 == pytest.approx(MASS * D**2 / 16, rel=1e-12)

    scale = {"C": MASS, "b0": MASS * L, "M": MASS}
    rot = (np.pi * H / L) ** 2 / 12  # (pi r / L)^2 = 2.68e-4
    sine = np.array([np.sin(np.pi / 4), 1.0])
    for ms, inv, pts, rotary in ((s, si, ("load", "M"), rot), (b, bi, (5, 9), 0.0)):
        q = physical(ms, *pts, sine)
        assert inv.C[1] @ q == pytest.approx(2 * MASS / np.pi, rel=1e-5)
        assert inv.b0 @ q == pytest.approx(MASS * L / np.pi, rel=1e-5)
        assert q @ inv.M_ff @ q == pytest.approx(MASS / 2 * (1 + rotary), rel=1e-5)
        assert abs(inv.C[0] @ q) < 1e-10 * scale["C"] and abs(inv.c_sq @ q) < 1e-10 * MASS * L
        assert np.abs(inv.G).max() < 1e-9 * np.abs(inv.M_ff).max()
    assert rot == pytest.approx(2.68e-4, rel=2e-3)
    q_s, q_b = physical(s, "load", "M", sine), physical(b, 5, 9, sine)
    ratio = (q_s @ si.M_ff @ q_s) / (q_b @ bi.M_ff @ q_b) - 1
    assert ratio == pytest.approx(rot, abs=1e-5)  # the strip's rotary inertia

    a = L / 4
    for ms, inv, pts, shear, tol in (
        (s, si, ("load", "M"), True, 1e-5),
        (b, bi, (5, 9), False, 1e-10),
    ):
        v_a, C, b0, Mff = static_shape_integrals(a, shear)
        q = physical(ms, *pts, np.array([v_a, 1.0]))
        assert inv.C[1] @ q == pytest.approx(C, rel=tol)
        assert inv.b0 @ q == pytest.approx(b0, rel=tol)
        assert q @ inv.M_ff @ q == pytest.approx(Mff, rel=tol)
    v_a, C_eb, _, M_eb = static_shape_integrals(a, False)
    q = physical(s, "load", "M", np.array([static_shape_integrals(a, True)[0], 1.0]))
    assert abs(si.C[1] @ q / C_eb - 1) > 1e-4 and abs(q @ si.M_ff @ q / M_eb - 1) > 4e-4

    w_ratio = s.frequencies[0] / b.frequencies[0] - 1
    d_l = rayleigh_lamb(1) / euler_bernoulli(1) - 1
    assert w_ratio == pytest.approx(d_l, rel=1e-2)

    eb = L**3 / (48 * E * I)
    shear = L / (4 * KAPPA_2D * G * A)
    flex_b = mode_set(beam, "1A(9y)").point_matrix(9)[1][1, 0]
    flex_s = mode_set(strip80, "1A(M.y)", reference=REFERENCE).point_matrix("M")[1][1, 0]
    assert flex_b == pytest.approx(eb, rel=1e-10)
    assert shear / eb == pytest.approx(1.0e-3, rel=5e-3)
    assert flex_s == pytest.approx(eb + shear, rel=6e-5)


# -- the interpolation element's equilibrium --------------------------------------------


def test_load_through_rbe3_at_quarter_span(strip80):
    """F = (2, -10) N through the RBE3 point "load" (the 9 nodes across x = L/4, found by
    nodes_on_segment; Simpson weights) on the simply supported strip (A.x, A.y, B.y held).

    Reactions K z - Q on the held DOFs against the beam's statics, -F_x at A.x and -3/4 F_y,
    -1/4 F_y at A.y, B.y: to 3e-8 of |F| (2.2e-9 measured; 7.5e-9 at 160 x 8). The 1e-10
    one would hope for is below float64 here: K's rigid translation is null only to
    round-off (row sums up to 4.8e-6 N/m against entries of 1.0e10 N/m), and the slender
    strip's bending displacement is locally nearly rigid, so K z cancels by ~12 (L/h)^3 =
    2e6: (K 1_y) . u alone is -2.1e-8 N here (measured; refining z with residuals in extended
    precision, free residual 1e-11 N, leaves the reactions as they are).

    Mid-span deflection (the section-average point M) against Timoshenko,
    11 F L^3/(768 E I) + F L/(8 kappa G A) (the shear term 7.2e-4 of the bending one):
    within 6e-5 (-1.8e-5 at 80 x 4, -1.3e-5 at 160 x 8, measured: the RBE3 load and
    support introduction, 2.4 % and 1.8 % of the shear term; Euler-Bernoulli alone is
    7.1e-4 off).
    """
    model = strip80
    F = np.array([2.0, -10.0])
    K = model.stiffness()
    Q = model.T.T @ model.coupling_forces("load", F)
    np.testing.assert_allclose(Q[[model.dof("load.x"), model.dof("load.y")]], F, rtol=1e-14)
    held = [model.dof(name) for name in REFERENCE]
    free = np.setdiff1d(np.arange(model.ndof), held)
    z = np.zeros(model.ndof)
    z[free] = sla.splu(K[free][:, free].tocsc()).solve(Q[free])
    reaction = (K @ z - Q)[held]
    statics = np.array([-F[0], -0.75 * F[1], -0.25 * F[1]])
    assert np.abs(reaction - statics).max() < 3e-8 * np.linalg.norm(F)
    assert np.abs((K @ z - Q)[free]).max() < 1e-8 * np.linalg.norm(F)  # equilibrium inside

    P = -F[1]
    bending = 11 * P * L**3 / (768 * E * I)
    timo = bending + P * L / (8 * KAPPA_2D * G * A)
    v_mid = z[model.dof("M.y")]
    assert -v_mid == pytest.approx(timo, rel=6e-5)
    assert -v_mid / bending - 1 > 6e-4
    v, _ = timoshenko_static(L / 2, L / 4)
    assert v * P == pytest.approx(timo, rel=1e-14)
