"""The four-bar with an elastic holed plate as coupler (cases/four_bar_plate.py).

References, all written here independently of flexdae:

- kinematics: the loop closure a e(th2) + b e(th3) - c e(th4) - d e_x = 0
  solved with scipy.optimize.fsolve at each crank angle, its time derivatives
  solved as 2 x 2 linear systems;
- the plate's mass, centre of mass and inertia: isoparametric quadrature over
  the mesh's quadratic triangles (collapsed 8 x 8 Gauss-Legendre rule, exact
  for these polynomial integrands), not flexdae's invariants;
- pin reactions and crank torque: the rigid four-bar's Newton-Euler
  equations (9 unknowns: the four pin forces and the torque) solved at every
  output time.

A stiff plate (E x 1e4) stands for the rigid coupler: its elastic effects on
angles and reactions are ~1e-4 of the steel plate's (deflections 1e-8 m).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import fsolve

import flexdae as fd
from flexdae.cases import four_bar_plate as fb
from flexdae.post.energy import energy_balance

A_, B_, C_, D_ = fb.CRANK_LENGTH, 0.35, fb.ROCKER_LENGTH, fb.GROUND_LENGTH
OMEGA = 3000 * 2 * np.pi / 60
STIFF = {
    "coords": "2N",
    "youngs_modulus": 2e15,
    "rtol": 1e-8,
    "dt_out": 2e-4,
    # the E x 1e4 plate from a quasi-static start needs the length-scaled elastic atol:
    # with "deflection" IDA fails at t = 0 (reported with the case)
    "elastic_atol": "length",
}


def e(th):
    return np.array([np.cos(th), np.sin(th)])


def eperp(th):
    return np.array([-np.sin(th), np.cos(th)])


def cross(r, f):
    return r[0] * f[1] - r[1] * f[0]


def four_bar_kinematics(th2):
    """th3, th4, w3, w4, al3, al4 at crank angles th2 (constant OMEGA), loop closure."""
    out, guess = [], np.array([0.9, 1.9])
    for t2 in th2:

        def loop(x, t2=t2):
            return A_ * e(t2) + B_ * e(x[0]) - C_ * e(x[1]) - D_ * np.array([1.0, 0.0])

        th3, th4 = fsolve(loop, guess, xtol=1e-13)
        guess = np.array([th3, th4])
        J = np.column_stack([B_ * eperp(th3), -C_ * eperp(th4)])
        w3, w4 = np.linalg.solve(J, -A_ * OMEGA * eperp(t2))
        rhs = A_ * OMEGA**2 * e(t2) + B_ * w3**2 * e(th3) - C_ * w4**2 * e(th4)
        al3, al4 = np.linalg.solve(J, rhs)
        out.append((th3, th4, w3, w4, al3, al4))
    return np.array(out).T


def plate_mass_properties(mesh, rho, t):
    """Mass, centre of mass (coupler frame) and inertia about it of a triangle6 mesh."""
    g, w = np.polynomial.legendre.leggauss(8)
    g, w = (g + 1) / 2, w / 2
    U, V = np.meshgrid(g, g, indexing="ij")
    W = np.outer(w, w) * (1 - U)
    xi, eta, W = U.ravel(), (V * (1 - U)).ravel(), W.ravel()
    L1, L2, L3 = 1 - xi - eta, xi, eta
    N = np.array([L1 * (2 * L1 - 1), L2 * (2 * L2 - 1), L3 * (2 * L3 - 1),
                  4 * L1 * L2, 4 * L2 * L3, 4 * L3 * L1])  # fmt: skip
    dxi = np.array([-(4 * L1 - 1), 4 * L2 - 1, 0 * xi, 4 * (L1 - L2), 4 * L3, -4 * L3])
    deta = np.array([-(4 * L1 - 1), 0 * xi, 4 * L3 - 1, -4 * L2, 4 * L2, 4 * (L1 - L3)])
    X = mesh.points[mesh.cells]  # (cells, 6, 2)
    x, y = np.einsum("kq,ck->cq", N, X[..., 0]), np.einsum("kq,ck->cq", N, X[..., 1])
    jac = np.einsum("kq,ck->cq", dxi, X[..., 0]) * np.einsum("kq,ck->cq", deta, X[..., 1])
    jac -= np.einsum("kq,ck->cq", deta, X[..., 0]) * np.einsum("kq,ck->cq", dxi, X[..., 1])
    dm = rho * t * jac * W
    m = dm.sum()
    c = np.array([(dm * x).sum(), (dm * y).sum()]) / m
    J = (dm * ((x - c[0]) ** 2 + (y - c[1]) ** 2)).sum()
    return m, c, J


def rigid_reactions(th2, kin, m3, sG, J3):
    """Force on the coupler at A and B (coupler frame) and the crank torque, rigid links."""
    rho, (w, h) = fb.RHO_STEEL, fb.BAR_SECTION
    m2, m4 = rho * w * h * A_, rho * w * h * C_
    J2, J4 = m2 * (A_**2 + w**2) / 12, m4 * (C_**2 + w**2) / 12
    out = []
    for t2, (th3, th4, w3, w4, al3, al4) in zip(th2, kin.T):
        R3 = np.array([[np.cos(th3), -np.sin(th3)], [np.sin(th3), np.cos(th3)]])
        A, O4 = A_ * e(t2), np.array([D_, 0.0])
        B = A + B_ * e(th3)
        r2, r4, rG = A / 2, O4 + C_ / 2 * e(th4), A + R3 @ sG
        aA = -A_ * OMEGA**2 * e(t2)
        a2 = aA / 2
        aG = aA + al3 * (np.array([[0, -1], [1, 0]]) @ (R3 @ sG)) - w3**2 * (R3 @ sG)
        a4 = C_ / 2 * (al4 * eperp(th4) - w4**2 * e(th4))
        # unknowns: F12 (ground on crank), F23 (crank on coupler), F43 (rocker on coupler),
        # F14 (ground on rocker), T (torque on the crank)
        M, rhs = np.zeros((9, 9)), np.zeros(9)
        I2 = np.eye(2)
        M[0:2, 0:2], M[0:2, 2:4], rhs[0:2] = I2, -I2, m2 * a2  # crank: F12 + F32
        M[2, 0:2] = [-(0 - r2)[1], (0 - r2)[0]]
        M[2, 2:4] = [(A - r2)[1], -(A - r2)[0]]  # (A - r2) x (-F23)
        M[2, 8] = 1.0
        rhs[2] = J2 * 0.0  # the crank turns at constant speed: alpha2 = 0
        M[3:5, 2:4], M[3:5, 4:6], rhs[3:5] = I2, I2, m3 * aG  # coupler
        M[5, 2:4] = [-(A - rG)[1], (A - rG)[0]]
        M[5, 4:6] = [-(B - rG)[1], (B - rG)[0]]
        rhs[5] = J3 * al3
        M[6:8, 4:6], M[6:8, 6:8], rhs[6:8] = -I2, I2, m4 * a4  # rocker: F34 + F14
        M[8, 4:6] = [(B - r4)[1], -(B - r4)[0]]
        M[8, 6:8] = [-(O4 - r4)[1], (O4 - r4)[0]]
        rhs[8] = J4 * al4
        x = np.linalg.solve(M, rhs)
        out.append(np.concatenate([R3.T @ x[2:4], R3.T @ x[4:6], [x[8]]]))
    return np.array(out).T


@pytest.fixture(scope="module")
def stiff():
    return fb.run(**STIFF)


def test_the_linkage_is_a_grashof_crank_rocker():
    """0.1 + 0.35 = 0.45 < 0.3 + 0.35 = 0.65 and the crank is the shortest link."""
    s, *mid, long = sorted([A_, B_, C_, D_])
    assert s + long < sum(mid) and s == A_
    assert fb.grashof(A_, B_, C_, D_) == "crank-rocker"
    assert fb.grashof(0.2, 0.35, 0.3, 0.1) == "double-crank"
    assert fb.grashof(0.3, 0.35, 0.3, 0.35) == "change-point"
    assert fb.grashof(0.3, 0.35, 0.1, 0.7) == "non-Grashof"
    model = fb.build(coords="2N")
    s0, _ = model.body("coupler").modes.point_matrix("B")
    assert s0 == pytest.approx([B_, 0.0], abs=1e-12)  # |AB| from the mesh


def test_stiff_plate_follows_the_closed_form_four_bar(stiff):
    """Coupler and rocker angles over one revolution (E x 1e4, 2N, rtol 1e-8) match
    the loop closure to 1e-6 rad (measured 5e-8 and 8e-8 rad)."""
    pr = fb.probes(stiff)
    th3, th4, *_ = four_bar_kinematics(OMEGA * stiff.t)
    err3 = np.abs(np.unwrap(pr["coupler_angle"]) - th3).max()
    err4 = np.abs(np.unwrap(pr["rocker_angle"]) - th4).max()
    print(f"angle errors: coupler {err3:.2e}, rocker {err4:.2e} rad")
    assert np.ptp(th4) > 0.5  # the rocker swings
    assert err3 < 1e-6 and err4 < 1e-6


def test_plate_mass_properties_from_the_mesh_match_flexdae_invariants():
    """Mass and first moment of the consistent-mass plate (flexdae) against quadrature."""
    mesh = fd.read_mesh(fb.MESHES["coarse"])
    m, c, J = plate_mass_properties(mesh, fb.RHO_STEEL, fb.THICKNESS)
    inv = fb.build(coords="2N").body("coupler").inv
    assert inv.mass == pytest.approx(m, rel=1e-12)
    np.testing.assert_allclose(inv.c0, m * c, rtol=1e-10)
    assert inv.J0 == pytest.approx(J + m * c @ c, rel=1e-10)


def test_stiff_plate_pin_reactions_match_rigid_newton_euler(stiff):
    """Pin forces on the coupler (coupler frame) and the crank torque of the stiff plate
    against the rigid four-bar's Newton-Euler equations with the plate's mass properties
    from the mesh. The median difference over the revolution is within 2e-3 of each
    signal's peak (measured 2.7e-4 .. 9.9e-4) and the largest within 2.5e-2 (measured
    3.1e-3 .. 1.2e-2, A_y_local): the stiff plate's elastic modes (up to 250 kHz) ring
    in the pin forces at a force amplitude that does not shrink with the stiffness
    (the ringing of a stiffer plate is faster, not weaker), and the 2e-4 s outputs
    sample that ringing."""
    mesh = fd.read_mesh(fb.MESHES["coarse"])
    m3, sG, J3 = plate_mass_properties(mesh, fb.RHO_STEEL, fb.THICKNESS)
    th2 = OMEGA * stiff.t
    ref = rigid_reactions(th2, four_bar_kinematics(th2), m3, sG, J3)
    pr = fb.probes(stiff)
    for key, r in zip(("A_x_local", "A_y_local", "B_x_local", "B_y_local", "crank_torque"), ref):
        d = np.abs(pr[key] - r) / np.abs(r).max()
        print(
            f"{key}: peak {np.abs(r).max():.4g}, error median {np.median(d):.2e} max {d.max():.2e}"
        )
        assert np.median(d) < 2e-3 and d.max() < 2.5e-2, key


@pytest.mark.parametrize(
    ("params", "match"),
    [
        ({"crank_length": 0.32, "ground_length": 0.9}, r"non-Grashof linkage"),
        ({"rocker_length": 0.05}, r"rocker-crank linkage, not a crank-rocker"),
        ({"mesh": "no/such.msh"}, r"neither one of"),
        ({"rpm": -1.0}, r"rpm"),
        ({"pin_coupling": "glue"}, r"pin_coupling"),
        ({"coords": "CB2", "cb_interface": "Q.x"}, r"Q"),
    ],
    ids=["non-grashof", "rocker shortest", "no mesh", "negative rpm", "coupling", "interface"],
)
def test_bad_parameters_are_named(params, match):
    with pytest.raises(fd.FlexdaeError, match=match):
        fb.build(**params)


@pytest.fixture(scope="module")
def elastic():
    kw = {"rtol": 1e-7, "dt_out": 1e-4}
    return {
        c: (fb.build(coords=c, **kw), fb.run(coords=c, **kw)) for c in ("CB16", "CB4", "2N1C(B.x)")
    }


@pytest.mark.parametrize(
    ("coords", "deflection_tol", "reaction_tol"),
    [("CB4", 3e-2, 3e-3), ("2N1C(B.x)", 1.2e-1, 2e-3)],
)
def test_elastic_sets_agree_with_a_large_craig_bampton_set(
    elastic, coords, deflection_tol, reaction_tol
):
    """Steel plate, 3000 rpm, one revolution at rtol 1e-7, against CB16 (16 fixed-interface
    modes + C(B.x)) on the same mesh: Nodal is out of reach over a revolution here (the
    dense body layer: 294 s per ms of motion on this mesh). Largest difference over the
    revolution relative to the reference's peak, measured: CB4 P_x 1.7e-2, P_y 1.6e-2,
    A_x 9.5e-4, B_y 1.6e-3; 2N1C(B.x) P_x 8.2e-2, P_y 2.4e-2, A_x 4.3e-4, B_y 6.9e-4.
    Energy balance (drive work against T + U) within 1e-4 of max(T + U) (measured
    <= 3e-5) and position drift below 1e-9 m (measured ~1e-11)."""
    ref = fb.probes(elastic["CB16"][1])
    model, res = elastic[coords]
    pr = fb.probes(res)
    assert np.abs(ref["P_y_local"]).max() > 5e-5  # the plate deflects (0.11 mm at P)
    for key, tol in (
        ("P_x_local", deflection_tol),
        ("P_y_local", deflection_tol),
        ("A_x_local", reaction_tol),
        ("B_y_local", reaction_tol),
    ):
        err = np.abs(pr[key] - ref[key]).max() / np.abs(ref[key]).max()
        print(f"{coords} {key}: {err:.2e} of the peak")
        assert err < tol, key
    assert energy_balance(res, model)["max_error"] < 1e-4
    assert res.drift["position"].max() < 1e-9
