"""Command line: ``flexdae run | modes | study | animate | plot | workprecision | stress``.

The CLI is the only place that prints. It sets single-threaded BLAS for the
small systems flexdae solves (threads spinning on 2 cores made small solves
several times slower) unless the user has set the variables.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import importlib  # noqa: E402
import importlib.util  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from flexdae.errors import FlexdaeError, InputError  # noqa: E402


def load_case(spec: str):
    """Import a case from a file path (``cases/slider_crank.py``) or a module name."""
    path = Path(spec)
    if path.suffix == ".py":
        if not path.exists():
            raise InputError(f"case file {spec!r} does not exist")
        name = path.stem
        mod_spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(mod_spec)
        sys.modules[name] = module
        mod_spec.loader.exec_module(module)
    else:
        try:
            module = importlib.import_module(spec.replace("-", "_"))
        except ImportError:
            try:
                module = importlib.import_module("cases." + spec.replace("-", "_"))
            except ImportError:
                raise InputError(
                    f"case {spec!r} is neither a .py file nor an importable module"
                ) from None
    for attr in ("PARAMETERS", "run", "probes"):
        if not hasattr(module, attr):
            raise InputError(f"case {spec!r} does not define {attr}")
    return module


def parse_sets(items) -> dict:
    out = {}
    for item in items or []:
        if "=" not in item:
            raise InputError(f"--set {item!r}: write name=value")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def progress_callback(t_end: float):
    """A tqdm bar on a terminal; None when not a TTY or tqdm is missing."""
    if not sys.stderr.isatty():
        return None, None
    try:
        from tqdm import tqdm
    except ImportError:
        return None, None
    bar = tqdm(total=t_end, unit="s", unit_scale=True, leave=False, mininterval=1.0, delay=1.0)
    state = {"t": 0.0}

    def cb(t):
        bar.update(t - state["t"])
        state["t"] = t

    return cb, bar


def versions() -> dict:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for pkg in ("flexdae", "scikit-sundae", "numpy", "scipy", "h5py"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = None
    return out


def run_case(module, params: dict, out: Path | None, *, quiet=False) -> dict:
    """Run a case; write probes.csv, results.h5 and run.json to ``out``."""
    from flexdae.scene import resolve

    p = resolve(module.PARAMETERS, params, module.__name__)
    cb, bar = (None, None) if quiet else progress_callback(float(p.get("t_end", 1.0)))
    t0 = time.perf_counter()
    try:
        res = module.run(**p, **({"progress": cb} if cb and _accepts_progress(module) else {}))
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t0
    probes = module.probes(res)
    info = {
        "case": module.__name__,
        "parameters": p,
        "versions": versions(),
        "stats": res.stats,
        "wall_time_total": wall,
        "success": res.success,
        "message": res.message,
    }
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        res.to_csv(out / "probes.csv", probes)
        res.save(out / "results.h5")
        (out / "run.json").write_text(json.dumps(info, indent=2, default=float))
    return {"results": res, "probes": probes, "info": info}


def _accepts_progress(module) -> bool:
    import inspect

    return "progress" in inspect.signature(module.run).parameters


def summary_text(run: dict) -> str:
    import numpy as np

    res, probes, info = run["results"], run["probes"], run["info"]
    lines = [res.summary(), f"parameters: {json.dumps(info['parameters'], default=str)}"]
    lines.append(f"{'probe':20s} {'min':>12s} {'max':>12s} {'rms':>12s}")
    for k, v in probes.items():
        v = np.asarray(v)
        lines.append(f"{k:20s} {v.min():12.5g} {v.max():12.5g} {np.sqrt(np.mean(v**2)):12.5g}")
    return "\n".join(lines)


def cmd_run(args):
    module = load_case(args.case)
    params = parse_sets(args.set)
    out = Path(args.out) if args.out else None
    run = run_case(module, params, out)
    print(summary_text(run))
    if args.export:
        if out is None:
            raise InputError("--export needs --out DIR")
        from flexdae.post.export import export_case

        pvd = export_case(run["results"], module, run["info"]["parameters"], out, every=args.every)
        print(f"exported {pvd}")
    if out is not None:
        print(f"wrote {out / 'probes.csv'}, {out / 'results.h5'}, {out / 'run.json'}")


def cmd_modes(args):
    from cases.slider_crank_study import print_modes

    print_modes(Path(args.out) if args.out else None, elements=args.elements)


def cmd_study(args):
    from cases.slider_crank_study import run_study

    if args.name.replace("_", "-") != "slider-crank":
        raise InputError(f"study {args.name!r}: the available study is 'slider-crank'")
    run_study(Path(args.out), quick=args.quick, echo=print)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="flexdae", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run one scene and write probes.csv, results.h5, run.json")
    r.add_argument("case", help="case file (cases/slider_crank.py) or module")
    r.add_argument("--set", action="append", metavar="NAME=VALUE", help="scene parameter")
    r.add_argument("--out", metavar="DIR")
    r.add_argument("--export", choices=["vtu"], help="also export deformed meshes")
    r.add_argument("--every", type=int, default=1, help="export every N-th output time")
    r.set_defaults(func=cmd_run)
    m = sub.add_parser("modes", help="print the paper's mode sets of the connecting rod")
    m.add_argument("--out", metavar="DIR", help="write the mode-shape figures here")
    m.add_argument("--elements", type=int, default=4)
    m.set_defaults(func=cmd_modes)
    s = sub.add_parser("study", help="the paper's study: six coordinate sets, figures, report")
    s.add_argument("name", help="slider-crank")
    s.add_argument("--out", metavar="DIR", default="out/study")
    s.add_argument("--quick", action="store_true", help="shorter runs (CI)")
    s.set_defaults(func=cmd_study)
    from flexdae.cli_stress import add_stress_command
    from flexdae.cli_viz import add_export_commands
    from flexdae.cli_wp import add_workprecision_command

    add_export_commands(sub)
    add_workprecision_command(sub)
    add_stress_command(sub)
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except FlexdaeError as e:
        print(f"flexdae: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
