"""Long runs and the energy balance: drift stays bounded, energy is accounted for,
memory stays flat.

Energy balance (``flexdae.energy.energy_balance``): for holonomic constraints
d(T + U + V)/dt = lam^T Phi_t + P_nc (Shabana 2005, sec. 3.9), so
E(t) - E(0) - W(t) must vanish to the integration error plus the quadrature
error of W at the output spacing. The tests below measure both and show the
balance error shrinking with rtol and the quadrature error with dt_out^2
(trapezoid) as theory says.

Long runs: 100 crank revolutions (2.5 s at 2400 rpm) of the paper's
slider-crank. GGL keeps the position constraint Phi to about its position
atol (rtol x L, see solve.tolerances) at every step, for any run length: the
drift does not grow. 1e-8 of the rod length (3e-9 m) therefore needs rtol
1e-9 (measured max |Phi| / L over 100 revolutions, 1N1C, at 1001 outputs:
9.6e-7 at rtol 1e-6, 1.2e-9 at rtol 1e-9, 3.2e-10 at rtol 1e-10; at 100001
outputs and rtol 1e-9: 3.2e-9). The velocity drift is held to the velocity
atol: 1.3e-7 to 2.3e-7 m/s at rtol 1e-9, i.e. 3e-9 of L x omega. Index 3
controls positions only: at rtol 1e-9 max |Phi| / L = 9.9e-10 but
|Phi_q v + Phi_t| reaches 2.8e-3 to 4.6e-3 m/s (its velocities are not
error-tested). Nodal, GGL, rtol 1e-6, 100 revolutions: 3.3e-9 L and 6.4e-6
m/s. The CI variant runs 20 revolutions; the full 100 are marked slow.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import flexdae as fd
from flexdae.mbs.bodies import rot
from flexdae.post.energy import energy_balance
from tests import models

L_ROD = models.ROD_LENGTH
OMEGA = 2400 * 2 * np.pi / 60  # rad/s
REV = 2 * np.pi / OMEGA  # 0.025 s


# -- the energy balance on small conservative and dissipative systems ----------------
def pendulum(theta0=1.0, damping=0.0):
    """Compound pendulum 2 kg, 0.8 m, J = 0.1 m L^2, released at rest at theta0."""
    L, M = 0.8, 2.0
    model = fd.Model("pendulum").add(
        fd.RigidBody(
            "bob",
            M,
            0.1 * M * L**2,
            points={"pin": (0.0, L)},
            position=-rot(theta0) @ np.array([0.0, L]),
            angle=theta0,
        ),
        fd.Revolute("O", ("bob", "pin"), ground=(0.0, 0.0)),
        fd.Gravity((0.0, -9.81)),
    )
    if damping:
        model.add(fd.TorsionalSpringDamper("damper", "bob", damping=damping))
    return model


def test_pendulum_energy_balance_closes_and_shrinks_with_rtol():
    """No driver, no damping: W = 0 and the balance is the energy drift.
    Measured max |E - E(0)| / max T over 2 s: 3.7e-5 at rtol 1e-6, 3.3e-7 at
    rtol 1e-8 (BDF error ~ rtol; the quadrature plays no part, W = 0)."""
    errs = {}
    for rtol in (1e-6, 1e-8):
        model = pendulum()
        eb = energy_balance(fd.simulate(model, 2.0, rtol=rtol, dt_out=1e-3), model)
        assert np.all(eb["work"] == 0.0)
        errs[rtol] = eb["max_error"]
    assert errs[1e-8] < 2e-6
    assert errs[1e-8] < errs[1e-6] / 30


def test_damped_pendulum_work_of_the_damper_closes_the_balance():
    """A torsional damper c = 0.2 N m s to the ground dissipates 1.73 J of the
    7.2 J in 2 s; the balance with its (negative) work closes to 5.3e-7 of the
    stored energy (measured, rtol 1e-8), while E itself falls by 24 %."""
    model = pendulum(damping=0.2)
    eb = energy_balance(fd.simulate(model, 2.0, rtol=1e-8, dt_out=1e-3), model)
    E = eb["kinetic"] + eb["strain"] + eb["potential"]
    assert eb["work_applied"][-1] == pytest.approx(E[-1] - E[0], rel=1e-5)
    assert eb["work_applied"][-1] < -0.2 * eb["scale"]
    assert np.all(np.diff(eb["work_applied"]) <= 1e-12)  # a damper only takes energy
    assert eb["max_error"] < 3e-6


def test_slider_crank_balance_with_driver_work_and_the_load_potential():
    """The paper's slider-crank over one revolution: the driver puts in 21.6 J
    of work, the load at node 2 (constant, global) has the potential 3 m g y.
    Measured balance error (Simpson) at dt_out 1e-5: 1.1e-6 at rtol 1e-6,
    9.7e-9 at rtol 1e-8; the trapezoid's quadrature error estimate is
    3.2e-4 at dt_out 1e-4 and 3.2e-6 at 1e-5 (second order, 100x)."""
    out = {}
    for rtol, dt in ((1e-6, 1e-5), (1e-8, 1e-5), (1e-8, 1e-4)):
        p = {"rtol": rtol, "dt_out": dt, "t_end": REV}
        res = models.run_slider_crank(**p)
        out[rtol, dt] = (res, energy_balance(res, models.model_of(p)))
    res, eb = out[1e-8, 1e-5]
    y2 = res.node_positions("rod")[:, 1, 1]  # node 2, global y
    np.testing.assert_allclose(
        eb["potential"], 3 * models.ROD_MASS * models.GRAVITY * y2, atol=1e-12
    )
    assert list(eb["work_drivers_by_joint"]) == ["drive"]
    assert 15.0 < eb["work_drivers"].max() and np.ptp(eb["potential"]) > 0.3
    assert out[1e-6, 1e-5][1]["max_error"] < 1e-5
    assert eb["max_error"] < 1e-7
    q4, q5 = out[1e-8, 1e-4][1]["quadrature_error"], eb["quadrature_error"]
    assert 50 < q4 / q5 < 200


# -- long runs: constraint drift, energy, memory -------------------------------------
def _drift_summary(res):
    dp, dv = res.drift["position"], res.drift["velocity"]
    q = len(dp) // 4
    return {
        "pos_rel": dp.max() / L_ROD,
        "pos_first": dp[:q].max() / L_ROD,
        "pos_last": dp[-q:].max() / L_ROD,
        "vel": dv.max(),
        "vel_first": dv[:q].max(),
        "vel_last": dv[-q:].max(),
    }


def _long(revs, formulation, rtol, dt_out, coords="1N1C"):
    p = {
        "coords": coords,
        "formulation": formulation,
        "rtol": rtol,
        "t_end": revs * REV,
        "dt_out": dt_out,
    }
    res = models.run_slider_crank(**p)
    return res, energy_balance(res, models.model_of(p)), _drift_summary(res)


def _check_ggl(res, eb, d, revs):
    print(
        f"{revs} revolutions GGL rtol 1e-9: max |Phi|/L {d['pos_rel']:.2e} (first quarter "
        f"{d['pos_first']:.2e}, last {d['pos_last']:.2e}), max |Phi_q v + Phi_t| "
        f"{d['vel']:.2e} m/s, energy balance {eb['max_error']:.2e} "
        f"(trapezoid estimate {eb['quadrature_error']:.1e}), {res.stats['steps']} steps"
    )
    assert res.t[-1] == pytest.approx(revs * REV)
    assert d["pos_rel"] < 1e-8
    assert d["vel"] < 1e-8 * L_ROD * OMEGA  # 7.7e-7 m/s
    assert d["pos_last"] < 3 * d["pos_first"] + 1e-10  # bounded, not growing
    assert eb["max_error"] < 1e-6


def test_20_revolutions_ggl_drift_below_1e_8_of_the_rod():
    """CI variant of the 100 revolutions (measured 20 revolutions at rtol 1e-9,
    20001 outputs: max |Phi| / L 2.2e-9, velocity drift 2.0e-7 m/s, energy
    balance 6.2e-9; 31 k steps, 5 s)."""
    res, eb, d = _long(20, "ggl", 1e-9, 2.5e-5)
    _check_ggl(res, eb, d, 20)


def test_20_revolutions_index3_holds_positions_not_velocities():
    """Index 3 at rtol 1e-9: positions held like GGL's, velocities only to
    mm/s (measured 20 revolutions: 9.9e-10 L; 4.6e-3 m/s), ten thousand times
    GGL's velocity drift."""
    res, eb, d = _long(20, "index3", 1e-9, 5e-4)
    print(f"20 revolutions index 3: max |Phi|/L {d['pos_rel']:.2e}, velocity {d['vel']:.2e} m/s")
    assert d["pos_rel"] < 1e-8
    assert d["vel"] > 100 * 7.5e-8


@pytest.mark.slow
def test_100_revolutions_ggl():
    """Measured at rtol 1e-9, 100001 outputs: max |Phi| / L 3.2e-9 (first
    quarter 2.2e-9, last 3.2e-9), velocity drift 2.3e-7 m/s, energy balance
    8.2e-9; 160 k steps, 25 s."""
    res, eb, d = _long(100, "ggl", 1e-9, 2.5e-5)
    _check_ggl(res, eb, d, 100)


@pytest.mark.slow
def test_100_revolutions_nodal_ggl():
    """Nodal coordinates (axial vibration at 2.7 kHz) for 100 revolutions:
    670 k steps at rtol 1e-6 (measured 22-31 s); max |Phi| / L 3.3e-9, velocity
    drift 6.4e-6 m/s."""
    res, eb, d = _long(100, "ggl", 1e-6, 2.5e-3, coords="Nodal")
    print(f"100 revolutions Nodal GGL rtol 1e-6: {d}")
    assert res.t[-1] == pytest.approx(100 * REV)
    assert d["pos_rel"] < 1e-5 and d["pos_last"] < 3 * d["pos_first"] + 1e-10


RSS = """
import json, resource, sys
from tests import models
revs, n, coords = float(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
res = models.run_slider_crank(coords=coords, t_end=revs * 0.025, dt_out=revs * 0.025 / (n - 1))
print(json.dumps({"T": len(res.t), "steps": res.stats["steps"],
                  "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def _peak_rss(revs, n=501, coords="1N1C"):
    out = subprocess.run(
        [sys.executable, "-c", RSS, str(revs), str(n), coords],
        cwd=Path(__file__).resolve().parents[1],  # the repository: tests.models
        capture_output=True,
        text=True,
        check=True,
        env={**__import__("os").environ, "OPENBLAS_NUM_THREADS": "1"},
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize(
    ("short", "long", "coords"),
    [
        (2, 20, "1N1C"),
        pytest.param(10, 100, "1N1C", marks=pytest.mark.slow),
        pytest.param(10, 100, "Nodal", marks=pytest.mark.slow),
    ],
)
def test_peak_memory_does_not_grow_with_run_length(short, long, coords):
    """At a fixed number of outputs (501) the peak RSS of a whole run in a fresh
    process does not depend on its length: Results are (T, n) arrays and
    nothing grows per step (a list of 671 k step times alone would be ~20 MB).
    Measured 1N1C: the same peak to 0.2 MB for 2, 10, 20 and 100 revolutions
    (1 k to 47 k steps); Nodal: 10 / 100 revolutions (84 k / 671 k steps)
    equal to 0.1 MB (the peak, ~200-300 MB, is set by the imports and the
    compiled residual)."""
    a, b = _peak_rss(short, coords=coords), _peak_rss(long, coords=coords)
    print(f"peak RSS {coords}: {short} rev {a['rss_mb']:.1f} MB, {long} rev {b['rss_mb']:.1f} MB")
    assert a["T"] == b["T"] == 501 and b["steps"] > 5 * a["steps"]
    assert b["rss_mb"] - a["rss_mb"] < 5.0
