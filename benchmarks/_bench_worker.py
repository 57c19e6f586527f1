"""One benchmark configuration of the slider-crank, run in its own process.

Used by ``bench_slider_crank.py``; not meant to be run by hand. It imports
flexdae and ``cases`` from whatever ``PYTHONPATH`` points to (the working tree
or the worktree of the old code), so it uses only what both have: the case's
``build``/``probes`` and ``flexdae.simulate``; the per-call timing captures
the callbacks that ``simulate`` hands to ``sksundae.ida.IDA``, whatever made
them (reported as not measured if that fails).

    python _bench_worker.py SPEC_JSON

SPEC_JSON keys: ``task`` ("run" or "reference"), ``model`` ("case" or
"rigid"), ``params`` (case parameters: coords, elements), ``t_end``,
``options`` (simulate options), ``preferred`` (options used only if this
code accepts them, e.g. ``{"linsolver": "auto"}``), ``repeat``, ``budget``
[s], ``probes`` (bool), ``time_calls`` (bool: time one call of the residual
and of the Jacobian that ``simulate`` hands to IDA).

Output: one JSON object per line on stdout, flushed as soon as it is known,
so that a run killed at its time budget still reports how far it got:
``{"event": "info" | "calls" | "progress" | "repeat" | "probes" |
"reference" | "error" | "done", ...}``.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

STARTED = time.perf_counter()  # the budget counts from the process start


def emit(event: str, **data) -> None:
    print(json.dumps({"event": event, **data}, default=_jsonable), flush=True)


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return str(x)


def rigid_model(fd, sc) -> object:
    """The slider-crank with a rigid connecting rod (the case's data, no load).

    The only definition of the benchmark's rigid model: the rod is a
    RigidBody of the rod's mass and slender-rod inertia m L^2 / 12.
    """
    Lc, Lr = sc.CRANK_LENGTH, sc.ROD_LENGTH
    rpm = sc.PARAMETERS["rpm"].default
    return fd.Model("rigid slider-crank").add(
        fd.RigidBody(
            "crank",
            sc.CRANK_MASS,
            sc.CRANK_INERTIA,
            points={"O": (-Lc / 2, 0), "A": (Lc / 2, 0)},
            position=(Lc / 2, 0),
        ),
        fd.RigidBody(
            "rod",
            sc.ROD_MASS,
            sc.ROD_MASS * Lr**2 / 12,
            points={"A": (-Lr / 2, 0), "B": (Lr / 2, 0)},
            position=(Lc + Lr / 2, 0),
        ),
        fd.RigidBody("slider", sc.SLIDER_MASS, sc.SLIDER_INERTIA, position=(Lc + Lr, 0)),
        fd.Revolute("O", ("crank", "O"), ground=(0, 0)),
        fd.Revolute("A", ("crank", "A"), ("rod", "A")),
        fd.Revolute("B", ("rod", "B"), ("slider", "cm")),
        fd.Prismatic("slide", ("slider", "cm")),
        fd.Driver("drive", "crank", fd.Motion.constant_speed(rpm * 2 * np.pi / 60)),
    )


def build(fd, sc, spec):
    if spec.get("model", "case") == "rigid":
        return rigid_model(fd, sc)
    return sc.build(**spec.get("params", {}))


def accepts(fd, sc, options: dict, name: str) -> str:
    """ "" if ``simulate`` takes ``options``, else why not (an error naming ``name``).

    Tried on a tiny run (the rigid model over 1e-4 s). An ``InputError`` or
    ``TypeError`` that does not name the option is raised.
    """
    try:
        fd.simulate(rigid_model(fd, sc), 1e-4, **{**options, "dt_out": 1e-4 / 2})
    except (fd.InputError, TypeError) as exc:
        if name in str(exc):
            return str(exc).splitlines()[0][:200]
        raise
    return ""


def choose_options(fd, sc, spec) -> tuple[dict, dict, bool]:
    """(options to use, preferred options dropped with the reason, progress accepted).

    A preferred option that this code does not have (or not with that
    value) is left out; so is the ``progress`` callback, used only to say how
    far a run killed at its budget got.
    """
    opts = dict(spec.get("options", {}))
    dropped = {}
    for name, value in spec.get("preferred", {}).items():
        why = accepts(fd, sc, {**opts, name: value}, name)
        if why:
            dropped[name] = f"{value!r} not accepted: {why}"
        else:
            opts[name] = value
    progress = not accepts(fd, sc, {**opts, "progress": lambda t: None}, "progress")
    return opts, dropped, progress


def time_calls(fd, model, opts: dict, seconds: float = 0.3) -> dict:
    """Seconds per call of the residual and the Jacobian that IDA is given.

    ``sksundae.ida.IDA`` is wrapped for one short ``simulate`` call (two
    output intervals) to capture the callbacks ``simulate`` passes to IDA
    (whatever backend made them, with simulate's own call counters) and the
    initial state of ``init_step``; each callback is then timed on that
    state. Independent of flexdae's internals; any failure is reported
    instead of a number.
    """
    out = {"residual": None, "jacobian": None, "why": ""}
    try:
        import sksundae.ida as sida

        seen = {}
        original = sida.IDA

        class Capturing(original):
            def __init__(self, resfn, **options):
                seen["res"], seen["options"] = resfn, options
                super().__init__(resfn, **options)

            def init_step(self, t0, y0, yp0):
                seen["state"] = (float(t0), np.array(y0, float), np.array(yp0, float))
                return super().init_step(t0, y0, yp0)

        sida.IDA = Capturing
        try:
            dt = opts.get("dt_out") or 1e-4
            fd.simulate(model, 2 * dt, **opts)
        finally:
            sida.IDA = original
        t0, y, yp = seen["state"]
        N = y.size
        r = np.zeros(N)
        res = seen["res"]
        out["residual"] = _per_call(lambda: res(t0, y, yp, r), seconds)
    except Exception as exc:  # noqa: BLE001 - the timing is optional
        out["why"] = f"residual: {type(exc).__name__}: {exc}"[:300]
        return out
    jac = seen["options"].get("jacfn")
    if jac is None:
        out["why"] = "jacobian: simulate gave IDA no jacfn (IDA's difference quotients)"
        return out
    try:
        pattern = seen["options"].get("sparsity")
        sparse = seen["options"].get("linsolver") == "sparse"
        JJ = np.zeros(pattern.nnz) if sparse and pattern is not None else np.zeros((N, N))
        cj = 1.0 / max(dt / 100, 1e-9)  # a typical 1/h; the cost does not depend on it
        out["jacobian"] = _per_call(lambda: jac(t0, y, yp, r, cj, JJ), seconds)
    except Exception as exc:  # noqa: BLE001
        out["why"] = f"jacobian: {type(exc).__name__}: {exc}"[:300]
    return out


def _per_call(f, seconds: float) -> float:
    """Mean time of ``f()`` over batches, the best batch mean (least disturbed)."""
    f()  # warm-up
    n, t = 1, 0.0
    while True:  # batch size taking >= 20 ms
        t0 = time.perf_counter()
        for _ in range(n):
            f()
        t = time.perf_counter() - t0
        if t >= 0.02:
            break
        n *= 4
    best, spent = t / n, t
    while spent < seconds:
        t0 = time.perf_counter()
        for _ in range(n):
            f()
        t = time.perf_counter() - t0
        spent += t
        best = min(best, t / n)
    return best


def _case():
    """The slider-crank of the flexdae imported: ``flexdae.cases`` (the installed cases),
    or an older worktree's top-level ``cases/`` (on sys.path) before they were installed."""
    try:
        from flexdae.cases import slider_crank as sc
    except ImportError:
        from cases import slider_crank as sc
    return sc


def run(spec) -> None:
    import flexdae as fd

    sc = _case()

    opts, dropped, use_progress = choose_options(fd, sc, spec)
    emit(
        "info",
        flexdae=os.path.dirname(fd.__file__),
        case=sc.__file__,
        options={k: v for k, v in opts.items()},
        dropped=dropped,
    )
    if spec.get("time_calls"):
        emit("calls", **time_calls(fd, build(fd, sc, spec), opts))
    t_end = float(spec["t_end"])
    budget = float(spec.get("budget", math.inf))
    calls = []  # seconds of each whole simulate call
    for k in range(int(spec.get("repeat", 1))):
        if k and time.perf_counter() - STARTED + 1.1 * max(calls) > 0.95 * budget:
            break  # the next repeat would not finish within the budget
        model = build(fd, sc, spec)
        t_call = time.perf_counter()
        last = [t_call]

        def progress(t, t_call=t_call, last=last, k=k):
            now = time.perf_counter()
            if now - last[0] > 1.0:
                last[0] = now
                emit("progress", repeat=k, t=float(t), elapsed=now - t_call)

        try:
            extra = {"progress": progress} if use_progress else {}
            res = fd.simulate(model, t_end, **opts, **extra)
        except fd.SolverError as exc:
            emit("error", message=f"SolverError: {str(exc).splitlines()[0][:500]}")
            return
        total = time.perf_counter() - t_call
        s = res.stats
        calls.append(total)
        emit(
            "repeat",
            repeat=k,
            total=total,
            **{k2: v for k2, v in s.items() if isinstance(v, (int, float, str))},
        )
        if k == 0 and spec.get("probes"):
            emit(
                "probes",
                t=np.asarray(res.t, float),
                probes={n: np.asarray(v, float) for n, v in sc.probes(res).items()},
            )
    emit("done")


def reference(spec) -> None:
    """The converged reference with flexdae's own work-precision reference run."""
    import flexdae as fd

    sc = _case()
    try:
        from flexdae.studies import workprecision as wp
    except ImportError:  # the old code (before flexdae/studies/)
        from flexdae import workprecision as wp
    from flexdae.scene import resolve

    params = resolve(sc.PARAMETERS, spec["params"], sc.__name__)
    emit("info", flexdae=os.path.dirname(fd.__file__), case=sc.__file__, options=params)
    rec = wp._run_point(sc.__name__, sc.__file__, params, 1)
    if rec["status"] != "ok":
        emit("error", message=rec["message"][:1000])
        return
    emit(
        "reference",
        params=params,
        t=rec["t"],
        probes=rec["probes"],
        stats={k: v for k, v in rec["stats"].items() if isinstance(v, (int, float, str))},
    )
    emit("done")


def main() -> None:
    spec = json.loads(sys.argv[1])
    try:
        {"run": run, "reference": reference}[spec.get("task", "run")](spec)
    except Exception as exc:  # noqa: BLE001 - reported to the parent as data
        emit("error", message=f"{type(exc).__name__}: {exc}"[:1000])


if __name__ == "__main__":
    main()
