"""The spin-up beam (Kane, Ryan & Banerjee 1987): cases/spin_up_beam.py.

Closed forms and independent references:

- first clamped bending frequency (beta_1 L)^2 sqrt(EI/(rho A L^4)) = 1.863 rad/s;
- the linear floating-frame model softens by omega^2 M_ff and nothing stiffens
  it: its bending stiffness vanishes at that frequency, the deflection blows
  up, and flexdae must stop with a SolverError that says so
  (``divergence_bound``), partial results kept;
- slow, low-speed spin-up: the tip follows the static deflection under the
  tangential inertia load, 11 rho A alpha L^5 / (120 EI), and the hub torque
  is the rigid beam's J alpha, J = rho A L^3 / 3;
- constant spin: the beam axis stretches by rho omega^2 L^3 / (3E) (linear
  axial theory) and the transverse deflection oscillates about zero;
- the axial stretch in each theory: a uniformly stretched circular arc (its
  arc-length change, exact theory) and u(L) + int v'^2/2 (von Karman);
- slow spin-up at 4 rad/s, where the centrifugal tension matters: the
  quasi-static deflection of the spinning beam with its geometric stiffness
  (``rotating_quasi_static_tip_deflection``, plain numpy).

Measured 2026-12-14 05:50 with ``flexdae.modes.stiffening``'s default element
membrane strain (rtol 1e-5 unless said; 10 elements; lumped mass; run times
on the shared 2-core machine):

- linear, 3N + tip stretch: stops at t = 7.18 s (Os = 4) and 4.73 s (Os = 10)
  at the 0.5 L bound, 1.6 s and 0.06 s;
- slow spin-up Os = 0.1, Ts = 60 s: tip within 1.3 % of the peak of the
  closed form over the whole history, hub torque within 1.0 %;
- axial stretch after spin-up: +0.51 % (Os = 4) and +0.52 % (Os = 10) from
  rho Os^2 L^3/(3E) = 2.140e-4 and 1.3375e-3 m;
- Os = 4, Ts = 60 s, to 40 s: peak -0.3754 m against -0.3710 m of the
  quasi-static reference, max error 1.18 % of its peak (3N + all axial
  shapes, 13 coordinates, 1.2 s) and 1.16 % (3N + foreshortening shapes,
  "3N1C(11x)6F", 10 coordinates, 0.2 s); 3N + one tip stretch locks: peak
  -0.114 m (70 % off);
- classic runs (Ts = 15 s, to 20 s), peak tip deflection, stiffened:
  Os = 4: Nodal -1.6269 m (17 s), 3N + all axial -1.6271 m (4 s),
  3N + foreshortening -1.6271 m (21 s); max difference from Nodal 0.19 %
  of the peak for both; Os = 10: 3N + all axial -3.3760 m (1.3 s),
  3N + foreshortening -3.3761 m (64 s: IDA follows the stiff axial content
  of the F shapes, hence ``axial_modes="all"`` stays the default);
- Os = 4, 4 elements, to 10 s: Nodal -1.6911 m, 3N + all axial -1.6912 m,
  max difference 0.08 % of the peak ("3N1C(5x)6F" is singular on 4
  elements: 4 axial DOFs for 7 axial shapes).
"""

import dataclasses

import numpy as np
import pytest

import flexdae as fd
from flexdae.cases import spin_up_beam as sb

L = sb.LENGTH


def run(**params):
    res = sb.run(**params)
    return res, sb.probes(res)


# ---------------------------------------------------------------------------
# closed forms of the case's helpers
# ---------------------------------------------------------------------------
def test_first_bending_frequency_matches_the_finite_element_beam():
    """(beta_1 L)^2 sqrt(EI/(rho A L^4)) = 1.8629 rad/s; the 3N basis on 10
    lumped-mass elements has 1.8544 (-0.46 %, the lumped mass's h^2 error), on
    40 elements 1.8624 (-0.03 %)."""
    assert sb.first_bending_frequency() == pytest.approx(1.8629, abs=1e-4)
    for elements, tol in ((10, 6e-3), (40, 5e-4)):
        w1 = sb.build(elements=elements).bodies[0].modes.frequencies[0]
        assert w1 == pytest.approx(sb.first_bending_frequency(), rel=tol)


def test_quasi_static_reference_at_rest_is_the_closed_form():
    """The numpy reference at omega = 0 is 11 rho A alpha L^5/(120 EI) (cubic
    Hermite elements are exact for the quintic deflection at the nodes up to
    the load's quadrature, exact here); at omega = 2 rad/s it is smaller,
    by the net stiffening of the first in-plane mode, (1.19 - 1) omega^2 / w1^2
    ~ 22 % (Southwell), measured 18 % (ratio 1.22; the first-mode estimate
    is rough)."""
    closed = sb.quasi_static_tip_deflection(0.5)
    assert sb.rotating_quasi_static_tip_deflection(0.5, 0.0) == pytest.approx(closed, rel=1e-8)
    ratio = closed / sb.rotating_quasi_static_tip_deflection(0.5, 2.0)
    assert 1.1 < ratio < 1.3


def test_axial_modes_build_the_basis():
    """'all' keeps every axial DOF of nodes 2..n, 'tip' one uniform stretch,
    'foreshortening' the stretch and the F shapes of all pairs of coords."""
    assert sb.coordinate_set("3N", "all", 5) == "3N4C(2x,3x,4x,5x)"
    assert sb.coordinate_set("3N", "tip", 11) == "3N1C(11x)"
    assert sb.coordinate_set("3N", "foreshortening", 11) == "3N1C(11x)6F"
    assert sb.coordinate_set("2N1A", "foreshortening", 11) == "2N1A1C(11x)6F"
    assert sb.coordinate_set("Nodal", "all", 11) == "Nodal"
    with pytest.raises(fd.InputError, match="axial_modes=none"):
        sb.coordinate_set("3N1C", "all", 11)
    with pytest.raises(fd.InputError, match="axial_modes"):
        sb.coordinate_set("3N", "some", 11)


# ---------------------------------------------------------------------------
# the axial stretch probe, in the beam's theory
# ---------------------------------------------------------------------------
def stretched_arc(elements: int, phi: float, eps: float) -> np.ndarray:
    """Nodal DOFs (body frame) of the beam bent into a circular arc of tip angle phi
    whose axis is stretched uniformly by eps: arc length (1 + eps) L, radius
    R = (1 + eps) L / phi, node j at R (sin th_j, 1 - cos th_j), section angle th_j =
    phi s_j / L (clamped root along body x)."""
    s = np.linspace(0.0, L, elements + 1)
    R, th = (1 + eps) * L / phi, phi * s / L
    u = np.zeros(3 * (elements + 1))
    u[0::3], u[1::3], u[2::3] = R * np.sin(th) - s, R * (1 - np.cos(th)), th
    return u


def test_exact_axial_stretch_is_the_arc_length_change():
    """A stretched arc (tip angle 1 rad, eps = 1e-4, 10 elements): the exact theory's
    stretch is eps L = 1 mm to 5e-4 of it (measured 1.0e-4; 20 and 40 elements
    7e-5, 2.4e-5); the von Karman formula u(L) + int v'^2/2, which takes the section
    angles for slopes, reads -0.216 m and the linear u(L) -1.58 m. A straight
    stretch u = eps x reads eps L in all three theories (to 1e-12)."""
    eps = 1e-4
    u = stretched_arc(10, 1.0, eps)
    assert sb.axial_stretch(u, "exact") == pytest.approx(eps * L, rel=5e-4)
    assert sb.axial_stretch(u, "von-karman") < -0.2
    assert sb.axial_stretch(u, "linear") == pytest.approx(u[-3], rel=1e-12)
    straight = np.zeros_like(u)
    straight[0::3] = eps * np.linspace(0.0, L, 11)
    for theory in fd.BEAM_THEORIES:
        assert sb.axial_stretch(straight, theory) == pytest.approx(eps * L, rel=1e-12)


def test_von_karman_axial_stretch_is_tip_axial_plus_foreshortening():
    """For von Karman the stretch is u(L) + int_0^L v'^2/2 dx (what the probe computed
    before it followed the theory), v' written here from the cubic Hermite shape
    functions and integrated with 4-point Gauss (exact): equal to 1e-12 on a
    deflected state with slopes up to 0.3."""
    n = 10
    h = L / n
    x = np.linspace(0.0, L, n + 1)
    u = np.zeros(3 * (n + 1))
    u[1::3] = 0.3 * L / np.pi * (1 - np.cos(np.pi * x / (2 * L))) * 2
    u[2::3] = 0.3 * np.sin(np.pi * x / (2 * L))
    u[0::3] = -1e-3 * x**2 / L
    g, w = np.polynomial.legendre.leggauss(4)
    t = 0.5 * (g + 1)
    dH = np.stack([-6 * t + 6 * t**2, 1 - 4 * t + 3 * t**2, 6 * t - 6 * t**2, 3 * t**2 - 2 * t])
    fore = 0.0
    for e in range(n):
        v1, r1, v2, r2 = u[3 * e + 1], u[3 * e + 2], u[3 * e + 4], u[3 * e + 5]
        slope = (dH[0] * v1 + h * dH[1] * r1 + dH[2] * v2 + h * dH[3] * r2) / h
        fore += 0.5 * h * (0.5 * w) @ slope**2
    assert sb.axial_stretch(u, "von-karman") == pytest.approx(u[-3] + fore, rel=1e-12)


def test_exact_spin_up_at_10_rad_s_stretches_the_axis_without_the_false_shortening(tmp_path):
    """beam_theory=exact, Os = 10 rad/s (default 3N + every axial DOF, 20 s). The
    centrifugal tension keeps the axis stretched all along: the probe stays above
    -1e-6 m (measured min -2.4e-8 m) and below 1.05 rho Os^2 L^3/(3E) = 1.404e-3 m
    (measured max 1.354e-3 m); after the spin-up it averages the closed form within
    2 % (measured +0.53 %). The von Karman formula on the same nodal displacements
    reads -6.9 mm at the peak lag (asserted < -5 mm): the value issue 12 reported.
    The results record the theory, also through results.h5 (``flexdae run``)."""
    res, pr = run(spin_rate=10.0, beam_theory="exact")
    assert res.success and res.bodies["beam"].beam_theory == "exact"
    steady = sb.steady_tip_elongation(10.0)
    stretch = pr["axial_stretch"]
    assert stretch.min() > -1e-6
    assert stretch.max() < 1.05 * steady
    assert stretch[res.t > 15.0].mean() == pytest.approx(steady, rel=0.02)
    vk_formula = sb.axial_stretch(res.nodal_displacements("beam"), "von-karman")
    assert vk_formula.min() < -5e-3
    res.save(tmp_path / "results.h5")
    back = fd.Results.load(tmp_path / "results.h5")
    assert back.bodies["beam"].beam_theory == "exact"
    np.testing.assert_array_equal(sb.probes(back)["axial_stretch"], stretch)


def test_probes_need_the_recorded_theory():
    """Results of fd.simulate record each flexible body's theory (so does a results
    file written as the run goes); results without it (files written before it was
    recorded) make the probe say how to give it instead of guessing."""
    model = sb.build(spin_rate=1.0)
    res = fd.simulate(model, 0.05, dt_out=0.01)
    assert res.bodies["beam"].beam_theory == model.bodies[0].beam_theory
    bare = dataclasses.replace(
        res,
        bodies={**res.bodies, "beam": dataclasses.replace(res.bodies["beam"], beam_theory=None)},
    )
    with pytest.raises(fd.InputError, match="with_beam_theories"):
        sb.probes(bare)
    pr = sb.probes(bare.with_beam_theories({"beam": "von-karman"}))
    assert pr["axial_stretch"].shape == res.t.shape
    with pytest.raises(fd.InputError, match="beam theory"):
        res.with_beam_theories({"beam": "exakt"})


# ---------------------------------------------------------------------------
# the linear model diverges above the first bending frequency, and says so
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("spin_rate", [4.0, 10.0])
def test_linear_model_diverges_and_stops_with_a_clear_error(spin_rate):
    """Linear FFRF model (Kane's 'conventional' theory): the transverse
    stiffness K - omega^2 M_ff vanishes as omega reaches w1 = 1.86 rad/s (and
    is negative above), so the quasi-static deflection under the spin-up load,
    ~ alpha / (w1^2 - omega^2), blows up there; flexdae must stop at the
    divergence bound (0.5 L) with a SolverError naming the cause and keep the
    results up to there. Measured: stops at 7.18 s, omega = 0.98 w1 (Os = 4),
    and at 4.73 s, omega = 0.91 w1 (Os = 10)."""
    with pytest.raises(fd.SolverError) as info:
        sb.run(spin_rate=spin_rate, geometric_stiffening=False, axial_modes="tip")
    err = info.value
    msg = str(err)
    assert "exceeds 0.5 x body length 10 m" in msg
    assert "geometric stiffening" in msg and "err.results" in msg
    res = err.results
    assert res is not None and not res.success
    assert res.t[-1] == pytest.approx(err.t) and err.t < 20.0
    # it is the approach to w1 that blows the deflection up
    omega_fail, _ = sb.spin_up_law(err.t, spin_rate, 15.0)
    assert 0.85 * sb.first_bending_frequency() < omega_fail
    tip = sb.probes(res)["tip_transverse"]
    assert abs(tip[-1]) > 0.45 * L  # the tip carries (nearly) the largest deflection
    assert np.abs(tip[res.t < 1.0]).max() < 0.05  # and it started small


# ---------------------------------------------------------------------------
# slow spin-up: quasi-static closed forms
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def slow_spin_up():
    """Os = 0.1 rad/s over Ts = 60 s: alpha <= 3.3e-3 rad/s^2, tip ~ 1 cm."""
    params = {"spin_rate": 0.1, "spin_up_time": 60.0, "t_end": 60.0, "dt_out": 0.1}
    return run(**params)


def test_slow_spin_up_follows_the_static_inertia_deflection(slow_spin_up):
    """Tip deflection = 11 rho A alpha(t) L^5/(120 EI) at every output time,
    within 2 % of its peak. Error budget: dynamic amplification of the
    spin-up's harmonic (2 pi/Ts / w1)^2 = 0.3 %, the start's free vibration of
    the same order, the lumped-mass load on 10 elements ~0.5 %, centrifugal
    effects (0.19 omega^2/w1^2) < 0.1 %. Measured 1.3 %."""
    res, pr = slow_spin_up
    _, alpha = sb.spin_up_law(res.t, 0.1, 60.0)
    ref = sb.quasi_static_tip_deflection(alpha)
    err = np.abs(pr["tip_transverse"] - ref).max() / np.abs(ref).max()
    assert err < 0.02


def test_slow_spin_up_hub_torque_is_rigid_inertia(slow_spin_up):
    """Hub torque = (rho A L^3 / 3) alpha(t) within 2 % of the peak torque.
    Budget: the lumped masses' inertia sum m_j x_j^2 is the trapezoidal rule
    of int rho A x^2, 1 + 1/(2 n^2) = +0.5 % on n = 10 elements; the elastic
    lag of the 1 cm deflection ~0.5 %. Measured 1.03 %."""
    res, pr = slow_spin_up
    _, alpha = sb.spin_up_law(res.t, 0.1, 60.0)
    J = sb.DENSITY * sb.AREA * L**3 / 3
    err = np.abs(pr["hub_torque"] - J * alpha).max() / np.abs(J * alpha).max()
    assert err < 0.02


@pytest.fixture(scope="module")
def classic_runs():
    """The two classic cases, stiffened, default basis (3N + axial), 20 s."""
    return {Os: run(spin_rate=Os) for Os in (4.0, 10.0)}


@pytest.mark.parametrize("spin_rate", [4.0, 10.0])
def test_constant_spin_stretches_the_axis_by_the_centrifugal_load(classic_runs, spin_rate):
    """After Ts the axis elongation u(L) + int v'^2/2 averages rho Os^2 L^3/(3E)
    (EA u'' = -rho A Os^2 x, u(0) = 0, u'(L) = 0): 2.140e-4 m at 4 rad/s,
    1.3375e-3 m at 10 rad/s; the residual bending oscillation and the lumped
    load shift it by < 1 %. Measured +0.51 % and +0.52 %."""
    res, pr = classic_runs[spin_rate]
    after = res.t > 15.0
    mean = pr["axial_stretch"][after].mean()
    assert mean == pytest.approx(sb.steady_tip_elongation(spin_rate), rel=0.02)


@pytest.mark.parametrize("spin_rate", [4.0, 10.0])
def test_after_spin_up_the_tip_oscillates_about_zero(classic_runs, spin_rate):
    """At constant spin there is no tangential load: the equilibrium in the
    hub frame is the straight beam, the motion a free oscillation about it.
    The centre of the late oscillation is within 1 % of the spin-up peak
    (measured 3.4e-6 and 6.2e-6 of it), and the stiffened model stays
    bounded (the late amplitude is below half the peak: measured 1.8 % and
    6.6 % of it)."""
    res, pr = classic_runs[spin_rate]
    tip = pr["tip_transverse"]
    after = res.t > 15.0
    peak = np.abs(tip).max()
    centre = 0.5 * (tip[after].max() + tip[after].min())
    assert abs(centre) < 0.01 * peak
    assert np.abs(tip[after]).max() < 0.5 * peak
    assert res.t[-1] == 20.0


def test_stiffened_nodal_and_modal_agree_on_a_coarse_mesh():
    """Same 4-element mesh, Os = 4, to t = 10 s (past the peak): Nodal (8
    coordinates) against 3N + axial (7), max |difference| of the tip
    deflection over the run relative to its peak < 1 % (measured 0.08 %,
    peaks -1.6911 / -1.6912 m; Nodal 1.6 s, 3N 0.1 s; 10 elements: the slow
    tier)."""
    params = {"spin_rate": 4.0, "elements": 4, "t_end": 10.0}
    res_n, pr_n = run(coords="Nodal", **params)
    res_m, pr_m = run(coords="3N", **params)
    a, b = pr_n["tip_transverse"], pr_m["tip_transverse"]
    assert np.abs(a - b).max() / np.abs(a).max() < 0.01


@pytest.mark.parametrize("axial_modes", ["all", "foreshortening"])
def test_slow_spin_up_at_4_rad_s_follows_the_spinning_quasi_static_deflection(axial_modes):
    """Os = 4 rad/s over Ts = 60 s: the tip follows the quasi-static deflection
    of the spinning beam with its centrifugal geometric stiffness
    (``rotating_quasi_static_tip_deflection``, independent numpy FE), peak
    -0.3710 m at 26.6 s, within 3 % of that peak up to t = 40 s. Budget:
    dynamics (2 pi/Ts / w(omega))^2 ~ 0.5 %, von Karman geometry at 4 % of L
    ~ 0.5 %, lumped load 0.5 %. Without the centrifugal terms the static
    deflection at 26.6 s would be -0.4217 m; the linear model diverges
    (omega > w1). Measured: peak -0.3754 m, error 1.18 % (3N + every axial
    DOF, 1.2 s) and 1.16 % (3N + tip stretch + 6 foreshortening shapes,
    0.2 s)."""
    res, pr = run(spin_rate=4.0, spin_up_time=60.0, t_end=40.0, dt_out=0.1, axial_modes=axial_modes)
    omega, alpha = sb.spin_up_law(res.t, 4.0, 60.0)
    ref = sb.rotating_quasi_static_tip_deflection(alpha, omega)
    err = np.abs(pr["tip_transverse"] - ref).max() / np.abs(ref).max()
    assert err < 0.03


def test_one_axial_stretch_locks_in_membrane():
    """The same slow spin-up with 3N + one uniform tip stretch: the stretch
    cannot follow the foreshortening -int v'^2/2 of the bent beam, the
    spurious membrane strain hardens bending (``flexdae.modes.stiffening``): the
    peak is far below the quasi-static -0.3710 m (measured -0.114 m, 31 % of
    it, 0.6 s); asserted below half of it."""
    res, pr = run(spin_rate=4.0, spin_up_time=60.0, t_end=40.0, dt_out=0.1, axial_modes="tip")
    omega, alpha = sb.spin_up_law(res.t, 4.0, 60.0)
    ref = sb.rotating_quasi_static_tip_deflection(alpha, omega)
    assert np.abs(pr["tip_transverse"]).max() < 0.5 * np.abs(ref).max()


# ---------------------------------------------------------------------------
# slow tier: the classic runs with the Nodal model and mesh refinement
# ---------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("spin_rate", [4.0, 10.0])
def test_modal_model_converges_to_nodal_as_bending_modes_are_added(classic_runs, spin_rate):
    """10 elements, 20 s, every axial DOF kept: 2N, 3N, 5N + axial against
    Nodal. max |difference| of the tip deflection over the run relative to
    its peak shrinks as modes are added, 5N within 10 %, its peak within 1 %.
    Measured 2026-12-14 (Os = 4 / 10): 2N 1.2 / 13 %, 3N 0.19 / 11 %,
    5N 0.05 / 2.7 %; peaks against Nodal's -1.6269 / -3.3792 m: 2N -0.25 /
    -1.7 %, 3N +0.01 / -0.09 %, 5N -0.04 / +0.01 %; the differences grow in
    the free oscillation after Ts (up to t = 10 s: 3N 0.11 / 3.1 %). Nodal
    runs 25-26 s (98 and 181 thousand steps) against 0.5-1.2 s for 3N (3-4
    thousand) on the loaded machine; the whole slow tier took 82 s."""
    _, pr_n = run(spin_rate=spin_rate, coords="Nodal")
    a = pr_n["tip_transverse"]
    peak = np.abs(a).max()
    errs = {}
    for coords in ("2N", "3N", "5N"):
        pr = (
            classic_runs[spin_rate][1]
            if coords == "3N"
            else run(spin_rate=spin_rate, coords=coords)[1]
        )
        errs[coords] = np.abs(pr["tip_transverse"] - a).max() / peak
        if coords == "5N":
            assert np.abs(pr["tip_transverse"]).max() == pytest.approx(peak, rel=0.01)
    assert errs["2N"] > errs["3N"] > errs["5N"]
    assert errs["5N"] < 0.1


@pytest.mark.slow
def test_stiffened_nodal_model_converges_under_mesh_refinement():
    """Peak tip deflection at Os = 4 (Ts = 15 s, to t = 10 s) on 4, 8, 16
    elements: successive differences shrink (ratio < 0.5; h^2 gives 0.25)
    and the 16-element value is within 2 % of the 8-element one. Measured
    2026-12-14: -1.6911 / -1.6332 / -1.6193 m (changes 0.0579, 0.0139 m,
    ratio 0.24; last change 0.86 % of the peak); the test takes 3.1 s."""
    peaks = [
        np.abs(
            run(spin_rate=4.0, coords="Nodal", elements=n, t_end=10.0)[1]["tip_transverse"]
        ).max()
        for n in (4, 8, 16)
    ]
    d1, d2 = abs(peaks[1] - peaks[0]), abs(peaks[2] - peaks[1])
    assert d2 < 0.5 * d1
    assert d2 < 0.02 * peaks[2]
