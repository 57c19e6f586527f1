"""Quasi-static modes (FlexibleBody ``quasi_static_above``) against closed forms.

A quasi-static mode j keeps its row of M (the inertia loads of the other
coordinates' accelerations) and its stiffness, but not its column: with the
other coordinates d,

    M_dd q_d'' + K_dd q_d + K_dj q_j = f_d
    M_jd q_d''          + K_jd q_d + K_jj q_j = f_j.

For a linear body with constant loads that is a linear system with constant
matrices: eliminating q_j gives Mr q_d'' + Kr q_d = g with Mr = M_dd - K_dj
K_jj^-1 M_jd, Kr = K_dd - K_dj K_jj^-1 K_jd, g = f_d - K_dj K_jj^-1 f_j, whose
solution from rest is q_s - sum_k phi_k c_k cos(w_k t) (Kr phi = w^2 Mr phi,
Phi c = q_s = Kr^-1 g), and q_j follows from its row. The tests integrate
flexdae's DAE and compare with that modal solution, computed here with numpy
from the body's K, M and Psi only (none of flexdae's equations).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

import flexdae as fd
from flexdae.dae.system import System

L_ROD, ELEMENTS, FORCE = 0.3048, 8, 30.0
LOAD_NODE, MID_NODE = 3, 5  # x = L/4 and L/2


def pinned_rod(modes: fd.ModeSet, above=None) -> fd.Model:
    """The paper's rod as a beam pinned at node 1 (frame welded to the ground), on a
    roller at its last node (the frame's reference conditions), a constant transverse
    force at L/4 from t = 0."""
    model = fd.Model("pinned_rod")
    model.add(
        fd.FlexibleBody("rod", modes, quasi_static_above=above),
        fd.Weld("pin", ("rod", 1)),
        fd.PointForce("load", ("rod", LOAD_NODE), (0.0, -FORCE)),
    )
    return model


def rod_beam() -> fd.Beam:
    sec = fd.Section.circle(6.35e-3)
    return fd.Beam(
        L_ROD, ELEMENTS, sec, fd.Material(2e11, 7.562e-2 / (L_ROD * sec.area)), mass="consistent"
    )


def closed_form(modes, qs, t):
    """Mid-span y displacement (T,) of the model above from rest, by modal superposition
    of the reduced system (module docstring); ``qs`` (m,) bool: the quasi-static modes."""
    K, M, Psi = modes.K, modes.M, modes.Psi
    f = -FORCE * Psi[3 * (LOAD_NODE - 1) + 1]
    d, j = np.flatnonzero(~qs), np.flatnonzero(qs)
    Kjj_inv = np.linalg.inv(K[np.ix_(j, j)]) if j.size else np.zeros((0, 0))
    Mr = M[np.ix_(d, d)] - K[np.ix_(d, j)] @ Kjj_inv @ M[np.ix_(j, d)]
    Kr = K[np.ix_(d, d)] - K[np.ix_(d, j)] @ Kjj_inv @ K[np.ix_(j, d)]
    g = f[d] - K[np.ix_(d, j)] @ Kjj_inv @ f[j]
    w2, Phi = sla.eig(Kr, Mr)
    w, Phi = np.sqrt(w2.real), Phi.real
    q_s = np.linalg.solve(Kr, g)
    c = np.linalg.solve(Phi, q_s)
    qd = q_s[None, :] - (np.cos(np.outer(t, w)) * c[None, :]) @ Phi.T
    qdd = ((w**2) * np.cos(np.outer(t, w)) * c[None, :]) @ Phi.T
    q = np.zeros((t.size, K.shape[0]))
    q[:, d] = qd
    if j.size:
        q[:, j] = (f[j][None, :] - qd @ K[np.ix_(j, d)].T - qdd @ M[np.ix_(j, d)].T) @ Kjj_inv.T
    return q @ Psi[3 * (MID_NODE - 1) + 1], w


def simulated(model, t_end=0.02):
    r = fd.simulate(model, t_end, dt_out=2e-5, rtol=1e-9)
    sl = System(model).layout.elastic_coordinates("rod")
    Psi = model.bodies[0].modes.Psi
    return r, r.q[:, sl] @ Psi[3 * (MID_NODE - 1) + 1]


@pytest.fixture(scope="module")
def cb():
    return fd.craig_bampton(rod_beam(), [f"{ELEMENTS + 1}x"])


def test_a_complete_craig_bampton_set_spans_the_nodal_coordinates(cb):
    """Every fixed-interface mode plus the constraint mode: the frequencies of the
    "Nodal" set, to round-off (the same space)."""
    nodal = fd.mode_set(rod_beam(), "Nodal")
    assert cb.size == nodal.size == 3 * (ELEMENTS + 1) - 3
    assert cb.labels[-1] == f"C({ELEMENTS + 1}x)"
    np.testing.assert_allclose(np.sort(cb.frequencies), np.sort(nodal.frequencies), rtol=1e-9)


def test_quasi_static_modes_follow_the_reduced_closed_form(cb):
    """Modes above 300 Hz quasi-static (N2..N23: the paper's rod's first bending mode is
    at 136 Hz), a step load: flexdae's mid-span history equals the closed form of the
    reduced system to 1e-6 of its peak (rtol 1e-9): two coordinates oscillate (N1 and
    C(9x)), the other 22 follow them."""
    model = pinned_rod(cb, above=300.0)
    qs = model.bodies[0].quasi_static
    assert qs.sum() == 22 and not qs[0] and not qs[-1]
    r, y = simulated(model)
    y_ref, w = closed_form(cb, qs, r.t)
    assert w.size == 2
    peak = np.abs(y_ref).max()
    assert np.abs(y - y_ref).max() <= 1e-6 * peak
    assert np.ptp(y[r.t > 0.01]) > 0.5 * peak  # it vibrates: not a static answer
    # the run says what it left quasi-static, and the highest frequency it kept: the
    # reduced system's (the closed form's), not the body's highest mode
    assert r.stats["quasi_static_modes"] == {"rod": 22}
    assert r.stats["stiffest_frequency"] == pytest.approx(w.max(), rel=1e-9)
    assert "quasi-static modes: rod 22" in r.summary()


def test_without_quasi_static_modes_the_body_rings_in_all_of_them(cb):
    """The same step load with every mode dynamic: the full modal solution (eigh of K, M,
    the reduced closed form with no quasi-static mode) to 1e-6 of its peak; and the
    quasi-static model differs from it by no more than the high modes' ringing, the
    closed-form amplitude sum_j |Psi_mid,j q_j,static| of the modes made quasi-static."""
    none = np.zeros(cb.size, dtype=bool)
    r, y = simulated(pinned_rod(cb))
    y_full, _ = closed_form(cb, none, r.t)
    peak = np.abs(y_full).max()
    assert np.abs(y - y_full).max() <= 1e-6 * peak
    qs = pinned_rod(cb, above=300.0).bodies[0].quasi_static
    y_qs, _ = closed_form(cb, qs, r.t)
    K, Psi = cb.K, cb.Psi
    f = -FORCE * Psi[3 * (LOAD_NODE - 1) + 1]
    j = np.flatnonzero(qs)
    ringing = np.abs(Psi[3 * (MID_NODE - 1) + 1, j] * np.linalg.solve(K[np.ix_(j, j)], f[j]))
    diff = np.abs(y_qs - y_full).max()
    assert 0 < diff <= 1.05 * ringing.sum()
    assert diff <= 0.02 * peak  # the paper's rod: the high modes' share of the deflection


def test_a_joint_on_a_quasi_static_mode_is_refused():
    """The slider-crank's rod in normal modes: every mode moves the slider pin's node
    axially, so joint B acts on the quasi-static ones: ModelError naming the rows and the
    way out, before any integration."""
    from tests.models import slider_crank

    model = slider_crank(coords="6N", mass="consistent", quasi_static_above=300.0)
    with pytest.raises(fd.ModelError, match=r"rows B\.x.*quasi-static modes.*craig_bampton"):
        fd.simulate(model, 1e-3)


def test_index3_with_quasi_static_modes_is_refused(cb):
    with pytest.raises(fd.InputError, match="index3.*quasi-static.*ggl"):
        fd.simulate(pinned_rod(cb, above=300.0), 1e-3, formulation="index3")


def test_a_negative_cut_off_is_refused(cb):
    with pytest.raises(fd.InputError, match=r"FlexibleBody 'rod'.*quasi_static_above"):
        fd.FlexibleBody("rod", cb, quasi_static_above=-1.0)
