"""Foreshortening (F) shapes whose pair is dependent on the shapes before it
are skipped, not refused (flexdae.modes.sets, issue 14).

The beam is the paper's connecting rod (tests/models.py) on 16
elements: L = 0.3048 m, solid circle d = 6.35e-3 m, E = 2.0e11 Pa, mass
0.07562 kg, simply supported (node 1 x, y and node 17 y held).

Why a pair can be dependent: the first normal modes are sines to the FE's
accuracy, and phi_1' phi_3' ~ cos(pi x/L) cos(3 pi x/L) = (cos(2 pi x/L) +
cos(4 pi x/L)) / 2, whose integral F(N1,N3) is a combination of F(N1,N1)
(~ x + sin(2 pi x/L) L/(2 pi)), F(N2,N2) (~ x + sin(4 pi x/L) L/(4 pi)) and
the axial constraint mode RC(17x) (u = x/L). A pair with a shape that does
not bend (RC(17x)) gives a zero F shape. The expected F shapes are computed
here independently: the cubic Hermite slopes written from the shape
functions and integrated with 5-point Gauss (the module uses 3 points and
pre-differentiated forms; both are exact for the degree-4 integrand).
"""

from __future__ import annotations

import logging
import re

import numpy as np
import pytest

from flexdae.errors import ModeSetError
from flexdae.fem.beam import Beam, Material, Section
from flexdae.modes.sets import mode_set
from tests.models import ROD_DIAMETER, ROD_LENGTH, ROD_MASS

L = ROD_LENGTH  # [m]
SECTION = Section.circle(ROD_DIAMETER)
MATERIAL = Material(2.0e11, ROD_MASS / (L * SECTION.area))
MASSES = ["lumped", "consistent"]
LOGGER = "flexdae.modes.foreshortening"


def rod(elements: int = 16, mass: str = "lumped") -> Beam:
    return Beam(L, elements, SECTION, MATERIAL, mass=mass)


def foreshortening(beam: Beam, psi_i: np.ndarray, psi_j: np.ndarray) -> np.ndarray:
    """u_ij at the nodes, u_ij(x) = -1/2 int_0^x psi_i' psi_j' dx, u_ij(0) = 0.

    Nodal DOFs (x, y, r) per node with r = v'; on an element of length h,
    v(s) = H1 v1 + h H2 r1 + H3 v2 + h H4 r2, s = (x - x_a) / h in [0, 1].
    """
    n_el = beam.n_nodes - 1
    h = L / n_el
    g, w = np.polynomial.legendre.leggauss(5)
    s, w = 0.5 * (g + 1.0), 0.5 * w * h
    # d/ds of H1 = 1 - 3s^2 + 2s^3, H2 = s - 2s^2 + s^3, H3 = 3s^2 - 2s^3, H4 = s^3 - s^2
    dH = np.stack([-6 * s + 6 * s**2, 1 - 4 * s + 3 * s**2, 6 * s - 6 * s**2, 3 * s**2 - 2 * s])

    def slope(psi, e):
        v1, r1, v2, r2 = psi[3 * e + 1], psi[3 * e + 2], psi[3 * e + 4], psi[3 * e + 5]
        return (dH[0] * v1 + h * dH[1] * r1 + dH[2] * v2 + h * dH[3] * r2) / h

    du = [-0.5 * w @ (slope(psi_i, e) * slope(psi_j, e)) for e in range(n_el)]
    return np.concatenate([[0.0], np.cumsum(du)])


def assert_axial_shape(col: np.ndarray, expected: np.ndarray) -> None:
    """col is purely axial with nodal values ``expected`` (to rounding, 1e-12)."""
    assert np.all(col[1::3] == 0) and np.all(col[2::3] == 0)
    np.testing.assert_allclose(col[0::3], expected, rtol=0, atol=1e-12 * np.abs(expected).max())


@pytest.mark.parametrize("mass", MASSES)
def test_dependent_pair_is_skipped_and_logged(mass, caplog):
    """'3N1C(17x)5F' used to raise (F(N1,N3) is a combination of N1..RC(17x),
    F(N1,N1), F(N1,N2), F(N2,N2), residual M-norm^2 ~ 4e-16); now it skips
    F(N1,N3), takes the next pairs in order, and logs the skipped pair."""
    beam = rod(16, mass)
    spec = "3N1C(17x)5F"
    with caplog.at_level(logging.INFO, logger=LOGGER):
        ms = mode_set(beam, spec)
    base = ("N1", "N2", "N3", "RC(17x)")
    pairs = [(0, 0), (0, 1), (1, 1), (1, 2), (2, 2)]
    assert ms.labels == base + tuple(f"F({base[i]},{base[j]})" for i, j in pairs)
    records = [r for r in caplog.records if r.name == LOGGER]
    assert len(records) == 1 and records[0].levelno == logging.INFO
    message = records[0].getMessage()
    assert "F(N1,N3)" in message and repr(spec) in message
    # full column rank, in the plain and in the mass-weighted sense
    assert np.linalg.matrix_rank(ms.Psi) == ms.size == 9
    assert np.linalg.cond(ms.M) < 1e12
    # the bending shapes are those of the set without F shapes; the F shapes
    # are the listed pairs' foreshortening (independent quadrature)
    other = mode_set(beam, "3N1C(17x)")
    assert np.array_equal(ms.Psi[:, :4], other.Psi)
    for k, (i, j) in enumerate(pairs):
        assert_axial_shape(ms.Psi[:, 4 + k], foreshortening(beam, other.Psi[:, i], other.Psi[:, j]))


@pytest.mark.parametrize(
    ("spec", "asked", "independent", "n_pairs", "dependent"),
    [
        # 5 bending pairs are independent; the 4 with RC(17x) (no bending) are zero
        (
            "3N1C(17x)6F",
            6,
            5,
            10,
            "F(N1,N3), F(N1,RC(17x)), F(N2,RC(17x)), F(N3,RC(17x)), F(RC(17x),RC(17x))",
        ),
        ("1N1C(17x)2F", 2, 1, 3, "F(N1,RC(17x)), F(RC(17x),RC(17x))"),
        # without RC(17x) F(N1,N3) is independent (nothing supplies u ~ x), F(N2,N4) is not
        ("4N10F", 10, 9, 10, "F(N2,N4)"),
    ],
)
@pytest.mark.parametrize("mass", MASSES)
def test_more_F_shapes_than_independent_pairs_raise(
    mass, spec, asked, independent, n_pairs, dependent
):
    message = (
        f"mode set '{spec}': {asked}F asks for {asked} foreshortening shapes, but only "
        f"{independent} of the {n_pairs} pairs of its "
    )
    with pytest.raises(ModeSetError, match=re.escape(message)) as info:
        mode_set(rod(16, mass), spec)
    assert f"(dependent: {dependent})" in str(info.value)
    assert f"at most {independent}F" in str(info.value)


@pytest.mark.parametrize("mass", MASSES)
def test_more_F_shapes_than_pairs_still_raise(mass):
    """The count check before any shape is built is unchanged."""
    with pytest.raises(ModeSetError, match=r"more foreshortening shapes than the 3 pairs"):
        mode_set(rod(16, mass), "2N4F")


@pytest.mark.parametrize("mass", MASSES)
@pytest.mark.parametrize(
    ("base", "n_other", "pairs"),
    [
        ("1N1C(17x)", 2, [(0, 0)]),
        ("2N", 2, [(0, 0), (0, 1), (1, 1)]),
        ("4N", 4, [(0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2)]),
    ],
)
def test_sets_without_dependent_pairs_unchanged(mass, base, n_other, pairs, caplog):
    """A set whose pairs are all independent keeps its labels and shapes: the
    other shapes are bit-identical to the set without F shapes, the F shapes
    are -1/2 int psi_i' psi_j' (for '1N1C(17x)1F': -1/2 int phi_1'^2, whose
    end value is -pi^2 a^2 / (4 L) for a sine of mid-span amplitude a, to
    1e-4), and nothing is logged."""
    beam = rod(16, mass)
    with caplog.at_level(logging.INFO, logger=LOGGER):
        ms = mode_set(beam, f"{base}{len(pairs)}F")
    assert not [r for r in caplog.records if r.name == LOGGER]
    other = mode_set(beam, base)
    assert other.size == n_other
    assert ms.labels == other.labels + tuple(
        f"F({other.labels[i]},{other.labels[j]})" for i, j in pairs
    )
    assert np.array_equal(ms.Psi[:, :n_other], other.Psi)
    for k, (i, j) in enumerate(pairs):
        expected = foreshortening(beam, other.Psi[:, i], other.Psi[:, j])
        assert_axial_shape(ms.Psi[:, n_other + k], expected)
    a = other.Psi[beam.dof("9y"), 0]
    assert ms.Psi[beam.dof("17x"), n_other] == pytest.approx(-(np.pi**2) * a**2 / (4 * L), rel=1e-4)


@pytest.mark.parametrize("mass", MASSES)
def test_zero_pairs_of_a_non_bending_shape_are_skipped_and_the_next_bending_pair_taken(
    mass, caplog
):
    """'1N2C(17x,9y)2F': the shapes are N1, RC(17x) (u ~ x, no bending) and RC(9y).
    The pairs in order are (N1,N1), (N1,RC(17x)), (RC(17x),RC(17x)), (N1,RC(9y)), ...;
    the two with RC(17x) have a zero foreshortening (v' = 0) and are skipped, named
    in one INFO record, and F(N1,RC(9y)) is taken: the set builds with full rank and
    its F shapes are -1/2 int psi_i' psi_j' of the listed pairs."""
    beam = rod(16, mass)
    spec = "1N2C(17x,9y)2F"
    with caplog.at_level(logging.INFO, logger=LOGGER):
        ms = mode_set(beam, spec, constraint_dofs=("17x", "9y"))
    assert ms.labels == ("N1", "RC(17x)", "RC(9y)", "F(N1,N1)", "F(N1,RC(9y))")
    records = [r for r in caplog.records if r.name == LOGGER]
    assert len(records) == 1 and records[0].levelno == logging.INFO
    message = records[0].getMessage()
    assert "F(N1,RC(17x)), F(RC(17x),RC(17x))" in message and repr(spec) in message
    assert np.linalg.matrix_rank(ms.Psi) == ms.size == 5
    other = mode_set(beam, "1N2C(17x,9y)", constraint_dofs=("17x", "9y"))
    assert np.array_equal(ms.Psi[:, :3], other.Psi)
    for k, (i, j) in enumerate([(0, 0), (0, 2)]):
        assert_axial_shape(ms.Psi[:, 3 + k], foreshortening(beam, other.Psi[:, i], other.Psi[:, j]))
