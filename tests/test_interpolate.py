"""flexdae.post.interpolate: the beam's centre line between nodes, frames by nearest time.

Expected values: the cubic Hermite element reproduces any cubic deflection
exactly (Euler-Bernoulli shape functions), and the axial field linearly.
"""

from __future__ import annotations

import numpy as np
import pytest

from flexdae.post.interpolate import centre_line, nearest_times


def test_a_cubic_deflection_is_drawn_exactly_between_the_nodes():
    L, n = 2.0, 5  # 4 elements
    x = np.linspace(0.0, L, n)

    def v(x):
        return 1e-3 * (x**3 - 0.5 * x**2)

    def dv(x):
        return 1e-3 * (3 * x**2 - x)

    reference = np.column_stack([x, np.zeros(n)])
    u = np.column_stack([0.01 * x, v(x)])  # axial: linear in x
    curve = centre_line(reference, u, dv(x), magnify=3.0, refine=8)
    xs = np.linspace(0.0, L, 4 * 8 + 1)
    np.testing.assert_allclose(curve[:, 0], xs + 3.0 * 0.01 * xs, atol=1e-14)
    np.testing.assert_allclose(curve[:, 1], 3.0 * v(xs), atol=1e-14)


def test_the_centre_line_turns_with_the_chord():
    x = np.linspace(0.0, 1.0, 3)
    c, s = np.cos(0.3), np.sin(0.3)
    reference = np.column_stack([c * x, s * x]) + (1.0, 2.0)
    u = np.column_stack([np.zeros(3), [0.0, 0.1, 0.0]])
    curve = centre_line(reference, u, np.zeros(3), refine=2)
    mid = curve[2]  # node 2, displaced 0.1 along the chord's normal
    np.testing.assert_allclose(mid, (1.0 + 0.5 * c - 0.1 * s, 2.0 + 0.5 * s + 0.1 * c), atol=1e-14)


@pytest.mark.parametrize(
    ("at", "expected"), [([0.0, 0.24, 0.26, 1.0, 9.0], [0, 0, 1, 2, 2]), ([0.25], [0])]
)
def test_nearest_times_takes_the_earlier_on_a_tie(at, expected):
    assert nearest_times(np.array([0.0, 0.5, 1.0]), np.array(at)).tolist() == expected
