"""results.h5: the schema version, the round trip, and the files that cannot be read.

Expected values: the slider-crank of tests/models.py (rod with coords="1N",
2400 rpm, crank along +X at t = 0) over 4 ms. Its slider starts at
x = r + L (crank length r, rod length L, all three bodies on the X axis) and
follows the rigid-link kinematics x = r cos(w t) + sqrt(L^2 - r^2 sin^2(w t)) to
within the rod's deformation (axial stretch and the bow's foreshortening: about
0.02 um over these 4 ms; the test allows 1 um). The loaded file must give back the same numbers
bit for bit. Every unreadable file raises ResultsFileError naming the file and
the problem, never an h5py / OSError / KeyError.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

import flexdae as fd
from flexdae.errors import FlexdaeError, ResultsFileError
from flexdae.post.results import SCHEMA_VERSION, SUPPORTED_SCHEMA_VERSIONS
from tests import models

h5py = pytest.importorskip("h5py")

T_END = 0.004  # s, about 1 rad of crank rotation
DT_OUT = 4e-4  # s


@pytest.fixture(scope="module")
def run() -> fd.Results:
    res = models.run_slider_crank(coords="1N", t_end=T_END, dt_out=DT_OUT)
    assert res.success, res.message
    return res


@pytest.fixture
def saved(run, tmp_path):
    """A results.h5 of the run in a fresh folder."""
    path = tmp_path / "results.h5"
    run.save(path)
    return path


def assert_same(back: fd.Results, res: fd.Results) -> None:
    assert back.status is res.status and back.message == res.message
    assert back.formulation == res.formulation
    for k in ("t", "q", "v", "a", "lam", "mu"):
        np.testing.assert_array_equal(getattr(back, k), getattr(res, k), err_msg=k)
    assert back.coord_names == res.coord_names and back.row_names == res.row_names
    assert set(back.bodies) == set(res.bodies) and set(back.joints) == set(res.joints)
    for name, b in res.bodies.items():
        bb = back.bodies[name]
        assert (bb.slice, bb.kind, bb.labels) == (b.slice, b.kind, b.labels)
    for key in ("drift", "energy"):
        for k, x in getattr(res, key).items():
            np.testing.assert_array_equal(getattr(back, key)[k], x, err_msg=f"{key}/{k}")
    new, old = models.slider_crank_probes(back), models.slider_crank_probes(res)
    for k in models.PROBES:
        np.testing.assert_array_equal(new[k], old[k], err_msg=k)
    assert back.stats == res.stats


# -- the round trip ---------------------------------------------------------------------
def test_round_trip_of_a_slider_crank_run_gives_back_the_same_numbers(run, saved):
    back = fd.Results.load(saved)
    assert_same(back, run)
    # the numbers are the physical ones (module docstring)
    r, L = models.CRANK_LENGTH, models.ROD_LENGTH
    w = 2400.0 * 2.0 * np.pi / 60.0  # rad/s
    x = back.coordinates("slider")["x"]
    assert x[0] == pytest.approx(r + L, abs=1e-9)
    rigid = r * np.cos(w * back.t) + np.sqrt(L**2 - (r * np.sin(w * back.t)) ** 2)
    np.testing.assert_allclose(x, rigid, rtol=0, atol=1e-6)
    assert back.t[-1] == pytest.approx(T_END, rel=1e-12)
    assert back.bodies["rod"].kind == "flexible" and back.bodies["rod"].Psi.shape[1] == 1


def test_the_file_carries_the_schema_version(saved):
    assert isinstance(SCHEMA_VERSION, int) and SCHEMA_VERSION in SUPPORTED_SCHEMA_VERSIONS
    with h5py.File(saved, "r") as h:
        v = h.attrs["schema_version"]
    assert isinstance(v, np.integer) and v == SCHEMA_VERSION
    assert f"\n{SCHEMA_VERSION}  " in fd.post.results.__doc__  # its row of the table


def test_a_file_written_before_the_version_attribute_loads_as_version_1(run, saved):
    with h5py.File(saved, "a") as h:
        del h.attrs["schema_version"]
    assert_same(fd.Results.load(saved), run)


# -- files that cannot be read ------------------------------------------------------------
def load_error(path, *parts) -> ResultsFileError:
    """Load ``path``; the ResultsFileError must quote the file and each of ``parts``."""
    with pytest.raises(ResultsFileError) as info:
        fd.Results.load(path)
    e = info.value
    assert isinstance(e, FlexdaeError) and not isinstance(e, OSError | KeyError)
    msg = str(e)
    assert repr(os.fspath(path)) in msg, msg
    for p in parts:
        assert p in msg, (p, msg)
    return e


def test_a_path_that_does_not_exist(tmp_path):
    load_error(tmp_path / "missing.h5", "does not exist")


def test_a_directory(tmp_path):
    load_error(tmp_path, "is a directory")


@pytest.mark.parametrize(
    "content",
    [np.random.default_rng(14).bytes(4096), b"", b"t,q\n0,1\n"],
    ids=["random-bytes", "empty", "csv"],
)
def test_a_file_that_is_not_hdf5(tmp_path, content):
    path = tmp_path / "results.h5"
    path.write_bytes(content)
    load_error(path, "is not an HDF5 file")


def test_a_truncated_file(saved):
    data = saved.read_bytes()
    saved.write_bytes(data[: len(data) // 2])
    load_error(saved, "is truncated", f"{len(data) // 2} bytes")


@pytest.mark.parametrize("version", [SCHEMA_VERSION + 1, 99])
def test_a_newer_schema_version_names_it_and_the_supported_ones(saved, version):
    with h5py.File(saved, "a") as h:
        h.attrs["schema_version"] = version
    load_error(
        saved,
        f"schema version {version}",
        "reads version",
        ", ".join(map(str, SUPPORTED_SCHEMA_VERSIONS)),
        "newer flexdae",
        "upgrade flexdae",
    )


@pytest.mark.parametrize("version", [0, -3])
def test_an_unknown_older_schema_version(saved, version):
    with h5py.File(saved, "a") as h:
        h.attrs["schema_version"] = version
    e = load_error(saved, f"schema version {version}", "reads versions 1, 2")
    assert "newer" not in str(e)


@pytest.mark.parametrize("value", ["1", 1.0, True])
def test_a_schema_version_that_is_not_an_integer(saved, value):
    with h5py.File(saved, "a") as h:
        h.attrs["schema_version"] = value
    load_error(saved, "'schema_version'", "not an integer")


@pytest.mark.parametrize(
    "item, kind",
    [
        ("q", "dataset"),
        ("lam", "dataset"),
        ("t", "dataset"),
        ("energy/kinetic", "dataset"),
        ("drift/position", "dataset"),
        ("bodies/rod/Psi", "dataset"),
        ("bodies/rod/x0", "dataset"),
        ("joints/B/rod/force", "dataset"),
        ("joints/B/rod", "group"),
        ("layout", "group"),
        ("bodies", "group"),
        ("energy", "group"),
    ],
)
def test_a_missing_dataset_or_group_is_named(saved, item, kind):
    with h5py.File(saved, "a") as h:
        assert item in h  # the run's file has it
        del h[item]
    load_error(saved, f"required {kind} /{item} is missing")


@pytest.mark.parametrize(
    "where, attr",
    [
        ("/", "message"),
        ("/", "formulation"),
        ("/", "stats"),
        ("/layout", "coord_names"),
        ("/bodies/rod", "slice"),
        ("/bodies/crank", "kind"),
        ("/joints/B", "bodies"),
    ],
)
def test_a_missing_attribute_is_named(saved, where, attr):
    with h5py.File(saved, "a") as h:
        del h[where].attrs[attr]
    load_error(saved, f"required attribute {attr!r} of {where} is missing")


def test_a_file_without_status_or_success_names_success(saved):
    with h5py.File(saved, "a") as h:
        del h.attrs["status"], h.attrs["success"]
    load_error(saved, "required attribute 'success' of / is missing")


def test_an_unknown_status_and_bad_json_are_named(saved, tmp_path):
    with h5py.File(saved, "a") as h:
        h.attrs["status"] = "fine"
    load_error(saved, "'status'", "'fine'", "reached_t_end")
    other = tmp_path / "other.h5"
    saved.rename(other)
    with h5py.File(other, "a") as h:
        h.attrs["status"] = "reached_t_end"
        h.attrs["options"] = "{not json"
    load_error(other, "attribute 'options' of / is not JSON")


def test_an_array_of_the_wrong_shape_is_named(run, saved):
    with h5py.File(saved, "a") as h:
        del h["v"]
        h["v"] = run.v[:-1]
    load_error(saved, "dataset /v has shape", f"T = {len(run.t)}")
