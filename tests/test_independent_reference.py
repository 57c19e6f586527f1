"""flexdae's elastic slider-crank against a reference that shares no code with it.

The reference (everything above the tests) imports only numpy and scipy and is
written from the equations in MISSION.md, not from flexdae:

- the paper's linear connecting rod (Shin & Yoo; data as in
  cases/slider_crank.py): 4 equal Euler-Bernoulli elements (axial linear,
  transverse cubic Hermite, Przemieniecki 1968 eq. 5.24 in the plane), lumped
  mass (half of each element's mass on the translations of its two end nodes,
  the rotations massless), the massless rotations condensed statically
  (exact: K_c = K_tt - K_tr K_rr^-1 K_rt on the translations);
- floating frame with the simply supported reference conditions (node 1 x, y
  and node 5 y held): the frame origin is node 1 and its x axis the chord
  through nodes 1 and 5;
- coordinate sets "Nodal" (all 7 free nodal translations) and "1N" (the first
  mass-normalised normal mode of K_c phi = w^2 M_t phi, M_t the lumped
  translation masses);
- the crank is driven, so the mechanism has the elastic coordinates as its only
  degrees of freedom: at each instant the crank tip (node 1) follows the drive,
  the frame angle and the slider position follow from the loop closure (node 5
  on the X axis, exact for any chord length L + u_5x), their velocities from
  the velocity closure, and the accelerations and the Lagrange multipliers
  from the virtual-work equations of the rod's mass points and the slider
  (r_k = R + A(theta) s_k, r_k'' from MISSION.md's kinematics, R = the crank
  tip) with the two slider-pin rows in an augmented linear solve. The
  result is an ODE in (q_f, q_f') integrated by scipy's DOP853 at rtol 1e-10,
  with no constraint drift, no DAE and no index reduction (flexdae integrates
  the GGL DAE with IDA in all coordinates).
- The crank's own mass and inertia do not enter: its motion is prescribed, so
  they load only the driver. Gravity is not part of the scene (only the load of
  3 m_rod g in -Y, fixed in the global frame, at node 2, x = L/4).

The reference is itself checked against closed forms: the rod's static
deflections and first frequency, the rigid slider-crank (a rigid rod with the
same lumped mass points) as E grows (100 E, 1000 E: error ~ 1/E), and the
axial chain's frequency in the Nodal ringing.

Runtime measured 13 s on a 2-core machine under a load of ~2 (the Nodal
reference ~5 s, the rigid limit ~2 s, flexdae ~4 s once its compiled kernels
are cached; a cold cache adds their compile time).

Outputs, with cases/slider_crank.py's names and signs: ``mid_y_local`` the
rod-frame y displacement of node 3 [m]; ``reaction_x_local`` /
``reaction_y_local`` the force ON the rod BY the slider at node 5, in the rod
frame [N] (x > 0: tension).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import eigh
from scipy.linalg.lapack import dgesv
from scipy.signal import butter, filtfilt

# -- the paper's data (MISSION.md; cases/slider_crank.py) ---------------------
CRANK_LENGTH = 1.524e-1  # m
ROD_LENGTH = 3.048e-1  # m
ROD_DIAMETER = 6.350e-3  # m
ROD_MASS = 7.562e-2  # kg
SLIDER_MASS = 3.781e-2  # kg
YOUNGS = 2.0e11  # Pa
GRAVITY = 9.81  # m/s^2, for the load only
OMEGA = 2400 * 2 * np.pi / 60  # rad/s
ELEMENTS = 4
LOAD_NODE = 2  # x = L/4
T_END = 0.0125  # s, half a revolution
DT_OUT = 1e-5  # s
ITILDE = np.array([[0.0, -1.0], [1.0, 0.0]])


# -- the rod: FE matrices and coordinate sets ---------------------------------
def _element_stiffness(E, A, I, h):
    """Planar frame element, DOFs (u1 v1 r1 u2 v2 r2)."""
    a, b = E * A / h, E * I / h**3
    k = np.zeros((6, 6))
    k[np.ix_([0, 3], [0, 3])] = a * np.array([[1.0, -1.0], [-1.0, 1.0]])
    bend = [[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h]]
    bend += [[-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]]
    k[np.ix_([1, 2, 4, 5], [1, 2, 4, 5])] = b * np.array(bend, float)
    return k


def rod_model(coords: str, youngs: float = YOUNGS) -> dict:
    """Lumped masses, mode matrices and reduced stiffness of the rod.

    Returns a dict with ``x0`` (n,) undeformed node x [m], ``mass`` (n,) [kg],
    ``E`` (n, 2, m) node translations per coordinate, ``K`` (m, m) and
    ``omega`` the reduced model's lowest natural frequency [rad/s].
    """
    n = ELEMENTS + 1
    h = ROD_LENGTH / ELEMENTS
    area, inertia = np.pi * ROD_DIAMETER**2 / 4, np.pi * ROD_DIAMETER**4 / 64
    K = np.zeros((3 * n, 3 * n))
    for e in range(ELEMENTS):
        d = slice(3 * e, 3 * e + 6)
        K[d, d] += _element_stiffness(youngs, area, inertia, h)
    mass = np.full(n, ROD_MASS / ELEMENTS)
    mass[[0, -1]] /= 2
    held = {0, 1, 3 * (n - 1) + 1}  # 1x, 1y, 5y: simply supported
    trans = [i for i in range(3 * n) if i % 3 != 2 and i not in held]
    rot = [i for i in range(3 * n) if i % 3 == 2]
    Ktt, Ktr, Krr = K[np.ix_(trans, trans)], K[np.ix_(trans, rot)], K[np.ix_(rot, rot)]
    Kc = Ktt - Ktr @ np.linalg.solve(Krr, Ktr.T)
    Mt = np.diag(mass[[i // 3 for i in trans]])
    w2, V = eigh(Kc, Mt)  # mass-normalised: V^T M_t V = I
    if coords == "Nodal":
        Psi = np.eye(len(trans))
    elif coords == "1N":
        Psi = V[:, :1]
    else:
        raise ValueError(coords)
    Efull = np.zeros((3 * n, Psi.shape[1]))
    Efull[trans] = Psi
    Enode = np.stack([Efull[0::3], Efull[1::3]], axis=1)  # (n, 2, m)
    Ex, Ey = Enode[:, 0].copy(), Enode[:, 1].copy()
    return {
        "x0": np.linspace(0.0, ROD_LENGTH, n),
        "mass": mass,
        "Ex": Ex,
        "Ey": Ey,
        "M_ff": Ex.T @ (mass[:, None] * Ex) + Ey.T @ (mass[:, None] * Ey),
        "E": Enode,
        "K": Psi.T @ Kc @ Psi,
        "omega": float(np.sqrt(w2[0])),
    }


# -- the mechanism reduced to the elastic coordinates --------------------------
def _instant(rod, load, t, q, qd):
    """Closure, then the augmented equations at one instant.

    Coordinates p = [theta, q_f (m), x_slider]; the frame origin R (node 1) is
    the crank tip c(t), known with its derivatives. Mass point k (the lumped
    nodes) moves as r_k = c + A(theta) s_k, s_k = s0_k + E_k q_f, so (B = A
    Itilde, MISSION.md) r_k'' = c'' + A (Jb_k p'' + a_k) with the body-frame
    Jacobian Jb_k = [Itilde s_k, E_k, 0] and a_k = -theta'^2 s_k + 2 theta'
    Itilde E_k q_f'. Virtual work of the points (the rotation A drops out of
    the mass matrix sum m_k Jb_k^T Jb_k) and of the slider, and the slider pin
    written in rod-frame components, A^T (r_5 - (x_slider, 0)) = 0, so that its
    multipliers lam are the pin force in the rod frame:
    [[M, P^T], [P, 0]] [p''; lam] = [Q; gamma].

    Returns (q_f'', force ON the rod BY the slider in the rod frame [N],
    theta [rad], x_slider'' [m/s^2]).
    """
    Ex, Ey, w = rod["Ex"], rod["Ey"], rod["mass"]  # (n, m), (n, m), (n,)
    m = Ex.shape[1]
    nq = m + 2
    ct, st = math.cos(OMEGA * t), math.sin(OMEGA * t)
    cdy = CRANK_LENGTH * OMEGA * ct
    cdd = (-CRANK_LENGTH * OMEGA**2 * ct, -CRANK_LENGTH * OMEGA**2 * st)
    sx, sy = rod["x0"] + Ex @ q, Ey @ q  # body-frame point positions
    vx, vy = Ex @ qd, Ey @ qd  # their elastic velocities E_k q_f'
    chord = float(sx[-1])  # sy[-1] == 0: 5y is held
    sa = -CRANK_LENGTH * st / chord  # node 5 on the X axis: c_y + chord sin(theta) = 0
    ca = math.sqrt(1.0 - sa * sa)
    # velocity closure of node 5 in Y: c_y' + theta' (A Itilde s_5)_y + (A E_5 q_f')_y = 0
    thd = -(cdy + sa * float(vx[-1]) + ca * float(vy[-1])) / (ca * chord)
    # a_k + A^T c'': all of A^T r_k'' except Jb_k p''
    gx = -(thd**2) * sx - 2 * thd * vy + (ca * cdd[0] + sa * cdd[1])
    gy = -(thd**2) * sy + 2 * thd * vx + (-sa * cdd[0] + ca * cdd[1])
    lx, ly = ca * load[0] + sa * load[1], -sa * load[0] + ca * load[1]  # load, rod frame
    k = LOAD_NODE - 1
    H = np.zeros((nq + 2, nq + 2))  # [[M, P^T], [P, 0]]
    H[0, 0] = w @ (sx * sx + sy * sy)
    H[0, 1 : 1 + m] = H[1 : 1 + m, 0] = (w * sx) @ Ey - (w * sy) @ Ex
    H[1 : 1 + m, 1 : 1 + m] = rod["M_ff"]
    H[m + 1, m + 1] = SLIDER_MASS
    H[nq, 1 : 1 + m] = H[1 : 1 + m, nq] = Ex[-1]  # d(A^T (r_5 - x_slider e_x))/dp
    H[nq, m + 1] = H[m + 1, nq] = -ca
    H[nq + 1, 0] = H[0, nq + 1] = chord
    H[nq + 1, m + 1] = H[m + 1, nq + 1] = sa
    rhs = np.zeros(nq + 2)
    rhs[0] = (w * gx) @ sy - (w * gy) @ sx - float(sy[k]) * lx + float(sx[k]) * ly
    rhs[1 : 1 + m] = -((w * gx) @ Ex + (w * gy) @ Ey) + lx * Ex[k] + ly * Ey[k] - rod["K"] @ q
    rhs[nq] = -gx[-1]
    rhs[nq + 1] = -gy[-1]
    sol = dgesv(H, rhs, overwrite_a=1, overwrite_b=1)[2]
    force = -sol[nq:]  # M p'' + P^T lam = Q: the pin's force on the rod is -lam
    return sol[1 : 1 + m], force, math.asin(sa), sol[m + 1]


def reference(coords, *, youngs=YOUNGS, t_end=T_END, dt_out=DT_OUT, start="undeformed"):
    """The reference histories of the probes (dict of arrays over ``t``).

    start : "undeformed" (q_f = q_f' = 0, as flexdae's default) or
        "quasi-static" (1N only: q_f and q_f' on the quasi-static solution at
        t = 0, so a stiff rod does not ring; used for the rigid limit).
    """
    rod = rod_model(coords, youngs)
    load = np.array([0.0, -3 * ROD_MASS * GRAVITY])
    m = rod["K"].shape[0]
    y0 = np.zeros(2 * m)
    if start == "quasi-static":
        # 1N: the frame motion does not depend on q_f (the mode has no 5x), and with
        # a mass-normalised mode q'' = F(t) - (w^2 - theta'^2) q; F(t) is q'' at q = 0.
        def qs(t):
            f = _instant(rod, load, t, np.zeros(m), np.zeros(m))[0]
            h = 1e-7
            th = [_instant(rod, load, t + d, np.zeros(m), np.zeros(m))[2] for d in (-h, h)]
            return f / (rod["omega"] ** 2 - ((th[1] - th[0]) / (2 * h)) ** 2)

        h = 1e-6
        y0 = np.concatenate([qs(0.0), (qs(h) - qs(-h)) / (2 * h)])

    def rhs(t, y):
        return np.concatenate([y[m:], _instant(rod, load, t, y[:m], y[m:])[0]])

    t = np.arange(0.0, t_end + 0.5 * dt_out, dt_out)
    sol = solve_ivp(rhs, (0.0, t[-1]), y0, method="DOP853", t_eval=t, rtol=1e-10, atol=1e-14)
    assert sol.success, sol.message
    out = [_instant(rod, load, ti, yi[:m], yi[m:]) for ti, yi in zip(t, sol.y.T)]
    u = np.einsum("kaj,jt->tka", rod["E"], sol.y[:m])
    return {
        "t": t,
        "mid_y_local": u[:, ELEMENTS // 2, 1],
        "reaction_x_local": np.array([o[1][0] for o in out]),
        "reaction_y_local": np.array([o[1][1] for o in out]),
        "slider_xdd": np.array([o[3] for o in out]),
        "theta": np.array([o[2] for o in out]),
        "omega": rod["omega"],
    }


def rigid_reaction(t):
    """Closed-form force ON a rigid rod BY the slider, rod frame, shape (T, 2) [N].

    The rod's mass is the lumped one (5 points, so J_G = sum m_k (x_k - L/2)^2);
    kinematics as in Norton, Design of Machinery, sec. 7.6. The slider's x
    equation gives F_x = -m_s x''; the rod's moment equation about the crank pin
    A gives F_y.
    """
    r, L, w = CRANK_LENGTH, ROD_LENGTH, OMEGA
    x0 = np.linspace(0.0, L, ELEMENTS + 1)
    mk = np.full(x0.size, ROD_MASS / ELEMENTS)
    mk[[0, -1]] /= 2
    J_G = mk @ (x0 - L / 2) ** 2
    ph = w * t
    th = np.arcsin(-r * np.sin(ph) / L)
    thd = -r * w * np.cos(ph) / (L * np.cos(th))
    thdd = (r * w**2 * np.sin(ph) + L * np.sin(th) * thd**2) / (L * np.cos(th))
    xdd = -r * w**2 * np.cos(ph) - L * (thdd * np.sin(th) + thd**2 * np.cos(th))
    e = np.stack([np.cos(th), np.sin(th)], axis=1)
    n = np.stack([-np.sin(th), np.cos(th)], axis=1)
    aA = -r * w**2 * np.stack([np.cos(ph), np.sin(ph)], axis=1)
    aG = aA + (L / 2) * (thdd[:, None] * n - (thd**2)[:, None] * e)
    load = np.array([0.0, -3 * ROD_MASS * GRAVITY])

    def cross(a, b):
        return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]

    Fx = -SLIDER_MASS * xdd
    # J_G th'' + (L/2) e x m aG = L e x F + (L/4) e x load, F = (Fx, Fy)
    rhs = J_G * thdd + (L / 2) * ROD_MASS * cross(e, aG) - (L / 4) * cross(e, load)
    Fy = (rhs / L + e[:, 1] * Fx) / e[:, 0]
    return np.stack([e[:, 0] * Fx + e[:, 1] * Fy, -e[:, 1] * Fx + e[:, 0] * Fy], axis=1)


def lowpass(x, cutoff_hz=1000.0, dt=DT_OUT):
    """Zero-phase 4th-order Butterworth low-pass (scipy.signal.filtfilt)."""
    b, a = butter(4, cutoff_hz * 2 * dt)
    return filtfilt(b, a, x)


# -- checks of the reference itself ----------------------------------------------
def test_reference_rod_static_deflection_is_nodally_exact():
    """The condensed Nodal stiffness reproduces the Euler-Bernoulli closed forms.

    Cubic Hermite elements are exact at the nodes for nodal loads, so under a
    transverse load P at node 2 (a = L/4) of the simply supported rod the
    deflections are v_2 = 9 P L^3 / (768 EI) and v_3 = 11 P L^3 / (768 EI)
    (e.g. Roark, table 8.1 case 1e), and an axial force F at node 5 stretches it
    by F L / (EA). Tolerance 1e-10: round-off of a 7x7 solve.
    """
    rod = rod_model("Nodal")
    EI = YOUNGS * np.pi * ROD_DIAMETER**4 / 64
    EA = YOUNGS * np.pi * ROD_DIAMETER**2 / 4
    L, P = ROD_LENGTH, 1.0
    # coordinates: 2x 2y 3x 3y 4x 4y 5x
    u = np.linalg.solve(rod["K"], np.array([0, P, 0, 0, 0, 0, P]))
    np.testing.assert_allclose(u[1], 9 * P * L**3 / (768 * EI), rtol=1e-10)
    np.testing.assert_allclose(u[3], 11 * P * L**3 / (768 * EI), rtol=1e-10)
    np.testing.assert_allclose(u[6], P * L / EA, rtol=1e-10)


def test_reference_first_mode_from_closed_form_flexibility():
    """The 1N frequency equals that of 3 lumped masses on the closed-form beam.

    With massless rotations and axial DOFs decoupled, the transverse part of
    the condensed lumped model is 3 masses m_rod / 4 at L/4, L/2, 3L/4 on a
    simply supported Euler-Bernoulli beam, whose flexibility coefficients are
    closed form (d_ij = x_i (L - x_j) (2 L x_j - x_j^2 - x_i^2) / (6 EI L), x_i
    <= x_j). Expected: w1^2 = 1 / (largest eigenvalue of F M), 851.87 rad/s
    (135.6 Hz). Tolerance 1e-10.
    """
    rod = rod_model("1N")
    EI = YOUNGS * np.pi * ROD_DIAMETER**4 / 64
    L = ROD_LENGTH
    x = L * np.array([0.25, 0.5, 0.75])
    F = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            a, b = min(x[i], x[j]), max(x[i], x[j])
            F[i, j] = a * (L - b) * (2 * L * b - b**2 - a**2) / (6 * EI * L)
    lam = np.linalg.eigvals(F * ROD_MASS / 4).real.max()
    np.testing.assert_allclose(rod["omega"], 1 / np.sqrt(lam), rtol=1e-10)
    np.testing.assert_allclose(rod["omega"], 851.871, rtol=1e-6)
    # the bending mode has no axial part (to round-off)
    assert np.abs(rod["E"][:, 0]).max() < 1e-12 * np.abs(rod["E"][:, 1]).max()


def test_rigid_closed_form_dead_centre():
    """At t = 0 (crank along +X, slider at its outer dead centre) the rigid rod
    carries the slider's inertia force m_s r w^2 (1 + r / L) = 545.96 N as
    tension (+x); transversally the slider carries the load's lever share,
    (L/4) / L of 3 m_rod g, upwards (the rod's mass accelerates along its axis
    only: theta'' = 0 there)."""
    F = rigid_reaction(np.array([0.0]))[0]
    r, L = CRANK_LENGTH, ROD_LENGTH
    np.testing.assert_allclose(F[0], SLIDER_MASS * r * OMEGA**2 * (1 + r / L), rtol=1e-12)
    np.testing.assert_allclose(F[0], 545.962, rtol=1e-6)
    np.testing.assert_allclose(F[1], 0.25 * 3 * ROD_MASS * GRAVITY, rtol=1e-12)


def test_reference_tends_to_the_rigid_mechanism():
    """As E grows the 1N reference's slider-pin force tends to the rigid one as 1/E.

    Started on the quasi-static solution (no ringing), the remaining difference
    is the quasi-static deflection's effect, proportional to 1/E. Measured
    (max |difference| / rigid peak, rod-frame x and y): E x 100: 3.09e-4,
    2.43e-3; E x 1000: 2.94e-5, 2.34e-4 (E x 1e4: 2.9e-6, 2.3e-5, not run:
    5 s). Asserted: at E x 1000 below 1e-4 and 1e-3 (3.4x and 4.3x margins),
    and the ratio between the two stiffnesses within 10 +- 2 (order 1 in 1/E).
    Also checked: the slider's own equation m_s X'' = -(force on the rod)_X
    (the sign and frame of the reaction), to 1e-9 N.
    """
    err = {}
    for factor in (1e2, 1e3):
        ref = reference("1N", youngs=factor * YOUNGS, start="quasi-static")
        rigid = rigid_reaction(ref["t"])
        peak = np.abs(rigid).max(axis=0)
        err[factor] = np.array(
            [
                np.abs(ref["reaction_x_local"] - rigid[:, 0]).max() / peak[0],
                np.abs(ref["reaction_y_local"] - rigid[:, 1]).max() / peak[1],
            ]
        )
        th = ref["theta"]
        fX = np.cos(th) * ref["reaction_x_local"] - np.sin(th) * ref["reaction_y_local"]
        np.testing.assert_allclose(SLIDER_MASS * ref["slider_xdd"], -fX, rtol=0, atol=1e-9)
    assert np.all(err[1e3] < [1e-4, 1e-3]), err
    assert np.all(np.abs(err[1e2] / err[1e3] - 10) < 2), err


@functools.cache
def _reference(coords):
    return reference(coords)


def test_nodal_reference_rings_at_the_axial_frequency():
    """The Nodal reference's slider force carries the rod's undamped axial mode.

    The undeformed start puts the rod under the slider's full dead-centre
    inertia force at once, so the rod rings axially: above 1 kHz the Nodal
    reaction_x is dominated by a ~2.7 kHz line (measured 2.61 kHz, FFT bin
    resolution of the 12.5 ms record ~80 Hz), the first mode of the axial chain
    springs EA/h with masses m/4 (nodes 2-4) and m/8 + m_s (node 5), node 1
    held: 2.83 kHz (the rotating rod frame and the moving crank pin shift it).
    Asserted within 15 % of the chain's frequency.
    """
    ref = _reference("Nodal")
    x = ref["reaction_x_local"] - lowpass(ref["reaction_x_local"])
    spectrum = np.abs(np.fft.rfft(x * np.hanning(x.size), n=1 << 16))
    f_peak = np.fft.rfftfreq(1 << 16, DT_OUT)[np.argmax(spectrum)]
    EA = YOUNGS * np.pi * ROD_DIAMETER**2 / 4
    k = EA / (ROD_LENGTH / ELEMENTS)
    K = k * (2 * np.eye(4) - np.eye(4, k=1) - np.eye(4, k=-1))
    K[3, 3] = k
    M = np.diag([ROD_MASS / 4] * 3 + [ROD_MASS / 8 + SLIDER_MASS])
    f_axial = np.sqrt(eigh(K, M, eigvals_only=True)[0]) / (2 * np.pi)
    assert abs(f_peak / f_axial - 1) < 0.15, (f_peak, f_axial)


# -- flexdae against the reference ------------------------------------------------
@pytest.fixture(scope="module", params=["1N", "Nodal"])
def pair(request):
    """(reference, flexdae) probe histories of one coordinate set on the same times."""
    import flexdae.cases.slider_crank as sc

    coords = request.param
    res = sc.run(
        coords=coords,
        elements=ELEMENTS,
        mass="lumped",
        youngs_modulus=YOUNGS,
        rpm=2400.0,
        crank_angle0=0.0,
        initial="undeformed",
        geometric_stiffening=False,
        formulation="ggl",
        rtol=1e-8,
        t_end=T_END,
        dt_out=DT_OUT,
    )
    ref = _reference(coords)
    np.testing.assert_allclose(res.t, ref["t"], rtol=0, atol=1e-12)
    return coords, ref, sc.probes(res)


# Measured agreement with flexdae at rtol 1e-8 (|max|f| - max|r|| / max|r|, and
# max |f - r| / max|r| over the 1251 output times), and the tolerances, ~5x
# above (a sensible margin for flexdae's adaptive step sequence, which moves
# these figures by up to ~2.5x between versions; the low-passed x peak moved
# 6x, 1.3e-7 -> 7.4e-7, when flexdae set IDA's step controller on 2026-12-18,
# inside its pointwise history difference): (quantity, low-pass) ->
# (peak measured, peak tol, pointwise measured, pointwise tol).
AGREEMENT = {
    "1N": {
        ("mid_y_local", False): (8.0e-8, 1e-6, 3.6e-7, 1.5e-6),
        # peak at t = 0 where both are the rigid m_s r w^2 (1 + r/L) exactly
        ("reaction_x_local", False): (2e-15, 1e-8, 5.5e-8, 5e-7),
        ("reaction_y_local", False): (6.8e-8, 1e-6, 4.1e-7, 1.5e-6),
    },
    "Nodal": {
        ("mid_y_local", False): (3.7e-9, 5e-8, 1.2e-8, 1e-7),
        ("reaction_x_local", False): (1.1e-7, 2e-4, 1.1e-4, 7e-4),
        ("reaction_y_local", False): (4.3e-6, 1e-4, 2.8e-5, 1.5e-4),
        ("reaction_x_local", True): (7.4e-7, 4e-6, 2.9e-6, 3e-5),
        ("reaction_y_local", True): (7.6e-9, 1e-7, 5.6e-8, 1.5e-6),
    },
}


def _errors(ref, fd, name, low_pass):
    r, f = ref[name], fd[name]
    if low_pass:
        r, f = lowpass(r), lowpass(f)
    peak = np.abs(r).max()
    return abs(np.abs(f).max() / peak - 1), np.abs(f - r).max() / peak


def test_flexdae_matches_the_independent_reference(pair):
    """Peaks and histories of mid_y_local, reaction_x_local, reaction_y_local.

    flexdae (GGL, IDA, rtol 1e-8) against the reference (DOP853, rtol 1e-10,
    its state converged to ~3e-8) over half a revolution from the undeformed
    start. Tolerances and measured values in ``AGREEMENT``. The differences are
    flexdae's integration error: they fall with its rtol (Nodal reaction_x
    pointwise 1.1e-4, 1.8e-5 at rtol 1e-8, 1e-9; 1N deflection 3.6e-7,
    3.9e-8; measured 2026-12-18), so the two codes solve the same
    equations. The Nodal reactions carry the rod's undamped ~2.7 kHz axial
    ringing (amplitude ~740 N against a 1 kHz low-passed peak of 652 N in x),
    whose phase error dominates their raw pointwise difference; low-passed at
    1 kHz (zero-phase Butterworth, both histories alike) they agree 38x
    (x) and 500x (y) closer. Reference peaks: 1N 16.81 mm, 545.96 N, 260.31
    N; Nodal 16.80 mm, 1204.6 N, 313.66 N (low-passed 652.1 N, 260.9 N).
    """
    coords, ref, fd = pair
    for (name, low_pass), (_, tol_peak, _, tol_pw) in AGREEMENT[coords].items():
        peak, pointwise = _errors(ref, fd, name, low_pass)
        what = f"{coords} {name}{' (low-passed at 1 kHz)' if low_pass else ''}"
        assert peak < tol_peak, f"{what}: peak differs by {peak:.2e} (tolerance {tol_peak:g})"
        assert pointwise < tol_pw, f"{what}: history differs by {pointwise:.2e} of the peak"


@pytest.mark.parametrize("coords", ["1N", "Nodal"])
def test_reference_peaks(coords):
    """The reference's own peaks (the numbers the docstring above quotes), to 1e-4,
    so a change in the reference itself shows."""
    ref = _reference(coords)
    expected = {
        "1N": (16.8117e-3, 545.962, 260.310),
        "Nodal": (16.8003e-3, 1204.63, 313.656),
    }[coords]
    for name, value in zip(("mid_y_local", "reaction_x_local", "reaction_y_local"), expected):
        np.testing.assert_allclose(np.abs(ref[name]).max(), value, rtol=1e-4, err_msg=name)
