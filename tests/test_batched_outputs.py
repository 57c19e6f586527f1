"""The batched post-processing equals the one-state-at-a-time equations.

``System.outputs_many`` evaluates the index-1 system, drift and energies for
many output times in batched products; it must give the same numbers as
``System.index1``, ``phi``, ``phi_q`` and ``energy`` (the straightforward
path the DAE residual also uses) to round-off: 1e-12 relative.
"""

import numpy as np
import pytest

import flexdae as fd
from flexdae.dae.system import System
from tests.models import slider_crank


# (Sets with an unnormalised residual attachment mode, e.g. 2N1A, have a mass
# matrix of condition ~1e14 in modal units; both paths then agree only to
# cond * eps, which says nothing about the batching.)
@pytest.mark.parametrize("coords", ["1N1C", "Nodal", "4N"])
def test_outputs_many_matches_single_state(coords):
    model = slider_crank(coords=coords).add(fd.Gravity())  # gravity exercises potential energy
    s = System(model)
    rng = np.random.default_rng(1)
    T = 6
    Q = rng.normal(size=(T, s.nq)) * 0.3
    V = rng.normal(size=(T, s.nq))
    t = rng.uniform(0.0, 0.1, T)
    o = s.outputs_many(t, Q, V)
    for k in range(T):
        a, lam = s.index1(t[k], Q[k], V[k])
        e = s.energy(Q[k], V[k])
        np.testing.assert_allclose(o["a"][k], a, rtol=1e-12, atol=1e-12 * np.abs(a).max())
        np.testing.assert_allclose(o["lam"][k], lam, rtol=1e-12, atol=1e-12 * np.abs(lam).max())
        for key in ("kinetic", "strain", "potential"):
            assert o[key][k] == pytest.approx(e[key], rel=1e-12, abs=1e-12)
        assert o["drift_position"][k] == pytest.approx(np.abs(s.phi(Q[k], t[k])).max(), rel=1e-12)
        dv = np.abs(s.phi_q(Q[k]) @ V[k] + s.phi_t(t[k])).max()
        assert o["drift_velocity"][k] == pytest.approx(dv, rel=1e-12)
