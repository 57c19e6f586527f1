"""Packing of the applied forces (``flexdae.dae.arrays.PACKERS``) and the spring's
free length when it is not given."""

from __future__ import annotations

import logging

import pytest

import flexdae as fd
from flexdae.dae import arrays
from flexdae.dae.system import System
from flexdae.mbs import forces


def _two_bodies(*extra) -> fd.Model:
    return fd.Model("pair").add(
        fd.RigidBody("a", 1.0, 0.1, position=(0.0, 0.0)),
        fd.RigidBody("b", 2.0, 0.2, position=(0.3, 0.4)),
        fd.Revolute("pin", ("a", "cm"), ground=(0.0, 0.0)),
        *extra,
    )


def test_every_resolved_force_kind_has_a_packer():
    kinds = {
        cls.kind
        for cls in vars(forces).values()
        if isinstance(cls, type) and isinstance(getattr(cls, "kind", None), str)
    }
    assert kinds == set(arrays.PACKERS)


def test_a_force_of_unknown_kind_is_named():
    class Odd:
        kind = "magnetic"
        name = "odd"
        bodies = [0]

        def __init__(self, spec):
            pass

    class OddForce(fd.SpringDamper):
        def resolve(self, bodies):
            return Odd(self)

    model = _two_bodies(OddForce("odd", ("a", "cm"), ("b", "cm"), stiffness=1.0))
    with pytest.raises(fd.ModelError, match="'odd'.*'magnetic'"):
        System(model)


def test_default_free_length_is_the_initial_distance_and_says_so(caplog):
    """b's centre starts at (0.3, 0.4) from a's: 0.5 m (3-4-5), and the log says so."""
    model = _two_bodies(fd.SpringDamper("s", ("a", "cm"), ("b", "cm"), stiffness=10.0))
    with caplog.at_level(logging.INFO, logger="flexdae.mbs.forces"):
        system = System(model)
    (spring,) = system.forces
    assert spring.l0 == pytest.approx(0.5, rel=1e-15)
    assert any("'s'" in r.getMessage() and "0.5 m" in r.getMessage() for r in caplog.records)
    # an explicit free length is taken as given, without a note
    caplog.clear()
    model = _two_bodies(
        fd.SpringDamper("s", ("a", "cm"), ("b", "cm"), stiffness=10.0, free_length=0.2)
    )
    with caplog.at_level(logging.INFO, logger="flexdae.mbs.forces"):
        (spring,) = System(model).forces
    assert spring.l0 == 0.2 and not caplog.records
