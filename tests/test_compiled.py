"""A scene compiles the equations of the parts it has, and only those
(``flexdae.dae.compiled``).

The compiled equations' numbers are held to the plain ones and to the
independent oracle in test_equations.py; this file checks what is compiled:
which kernels a scene's generated modules hold, that the stand-ins of absent
parts keep the kernels' signatures, that a change to one kernel renames only
the modules that use it, and what the first compile says.
"""

from __future__ import annotations

import inspect
import logging

import numpy as np
import pytest

from flexdae.dae import compiled
from flexdae.dae import equations as plain
from flexdae.dae.equations import absent
from flexdae.dae.system import System
from tests.models import slider_crank, sprung_pendulum

pytestmark = pytest.mark.skipif(not compiled.AVAILABLE, reason="numba is not installed")

BEAM_KERNELS = ("vk_element", "cr_element", "cr_local", "nl_projected", "nl_data")


def _namespace(have) -> set:
    """Every name that the scene's generated modules define (after ``module(have)``)."""
    names = _module_names(have)
    return {
        n
        for g in compiled.GROUPS
        for n in vars(compiled._modules[names[g]])
        if not n.startswith("_")
    }


def test_parts_of_the_models():
    """The parts read off the packed arrays are the ones the models were built with."""
    rigid = System(sprung_pendulum()).arrays.I
    modal = System(slider_crank(coords="1N1C")).arrays.I
    exact = System(slider_crank(coords="Nodal", beam_theory="exact")).arrays.I
    assert compiled.parts(rigid) == {"springs"}
    assert compiled.parts(modal) == frozenset()
    # lumped mass: the nodal rotations are coordinates without inertia
    assert compiled.parts(exact) == {"beams", "exact", "massless"}


def test_a_rigid_scene_compiles_no_beam_kernel():
    """The four-bar (rigid links, a spring): no beam element's source in any of its
    modules, and its entry points run on stand-ins of the beam energies."""
    have = compiled.parts(System(sprung_pendulum()).arrays.I)
    System(sprung_pendulum()).equations("numba")
    names = _module_names(have)
    for group in compiled.GROUPS:
        text = compiled.cache_dir().joinpath(names[group] + ".py").read_text()
        assert "flexdae/fem/beam" not in text, group
    defined = _namespace(have)
    assert not defined & set(BEAM_KERNELS)
    assert {"spring_forces", "add_spring_jacobians"} <= defined


def test_a_linear_modal_scene_compiles_no_exact_element():
    have = compiled.parts(System(slider_crank(coords="1N1C")).arrays.I)
    System(slider_crank(coords="1N1C")).equations("numba")
    defined = _namespace(have)
    assert not defined & set(BEAM_KERNELS)
    assert "massless_rows" in defined  # its stand-in


def test_stand_ins_keep_the_kernels_signatures():
    """Each stand-in takes the arguments of the kernel it replaces, and the real
    kernel is where PARTS says it is (its source file)."""
    for part, (files, functions) in absent.PARTS.items():
        for name in functions:
            real = getattr(plain, name)
            stand_in = getattr(absent, name)
            assert inspect.signature(real) == inspect.signature(stand_in), (part, name)
            path = inspect.getsourcefile(real).replace("\\", "/")
            assert any(path.endswith(f) for f in files), (part, name, path)


def test_a_kernel_change_renames_only_the_modules_that_use_it(monkeypatch):
    """Editing the exact element renames the beams module of an exact scene and
    those that import it (massless, entry), and nothing of a rigid scene."""
    rigid = frozenset({"springs"})
    exact = frozenset({"beams", "exact", "massless"})
    before = {h: _module_names(h) for h in (rigid, exact)}
    read = compiled._read

    def edited(path):
        text = read(path)
        return text + "\n# an edit\n" if path.endswith("beam_exact.py") else text

    monkeypatch.setattr(compiled, "_read", edited)
    after = {h: _module_names(h) for h in (rigid, exact)}
    assert after[rigid] == before[rigid]
    changed = {g for g in compiled.GROUPS if after[exact][g] != before[exact][g]}
    assert changed == {"beams", "massless", "entry"}


def _module_names(have) -> dict:
    """The module name of every group for the parts ``have``, as ``compiled._write``
    names them, without writing anything."""
    import hashlib

    names = {}
    for group in compiled.GROUPS:
        text = compiled.group_source(group, have, names)
        digest = hashlib.sha256(text.encode()).hexdigest()[:12]
        names[group] = compiled._stem(group, have) + "_" + digest
    return names


def test_first_compile_says_what_it_does(monkeypatch, caplog):
    """A scene whose entry points are not in the cache logs one line before its
    compile and one after, with the time it took. (Here the machine code is in
    numba's cache already, so 'compiling' is a load: the test checks the words.)"""
    monkeypatch.setattr(compiled, "_modules", {})
    monkeypatch.setattr(compiled, "_scenes", {})
    monkeypatch.setattr(compiled, "_cached", lambda path, functions: False)
    monkeypatch.setenv("FLEXDAE_COMPILE_JOBS", "1")
    system = System(sprung_pendulum())
    with caplog.at_level(logging.INFO, logger="flexdae.dae.compiled"):
        mod = system.equations("numba")
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == 2
    assert lines[0].startswith("compiling the equations of this scene (bodies and joints, springs)")
    assert lines[1].startswith("compiled the equations of this scene in ")
    # the result is the same function as the plain one
    N = system.layout.size("ggl")
    y = np.random.default_rng(1).normal(size=N) * 1e-2
    res_c, res_p = np.empty(N), np.empty(N)
    system.residual_function("ggl", "numba")(0.1, y, y, res_c)
    system.residual_function("ggl", "python")(0.1, y, y, res_p)
    assert mod.READY
    np.testing.assert_allclose(res_c, res_p, rtol=1e-13, atol=1e-13 * np.abs(res_p).max())
