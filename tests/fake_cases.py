"""A case module that misbehaves on purpose, for the runner's tests (tests/test_stress.py,
tests/test_runner.py): its point ``mode`` hangs, kills its process, raises a raw
exception, a SolverError or an InputError. Written to a file by the tests."""

MISBEHAVING_CASE = """
import os, time
import flexdae as fd
from flexdae.scene import Parameter

PARAMETERS = {"mode": Parameter("ok", "-", "what run() does")}
STRESS_SWEEPS = {
    "size": 1.0,
    "base": {},
    "full": {"modes": [(m, {"mode": m}) for m in ("hang", "crash", "raw", "flexdae", "ok")]},
    "quick": {"modes": [(m, {"mode": m}) for m in ("hang", "crash", "raw", "flexdae", "ok")]},
}


def build(**params):
    return fd.Model("nothing")


def run(**params):
    mode = params.get("mode", "ok")
    if mode == "hang":
        time.sleep(60)
    if mode == "crash":
        os._exit(3)
    if mode == "raw":
        raise ValueError("a raw error from inside the model")
    if mode == "flexdae":
        raise fd.SolverError("IDA stopped at t = 0.5 s: test", t=0.5)
    raise fd.InputError("nothing to run")
"""
