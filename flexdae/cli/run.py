"""``flexdae run``: one scene, its probes, results and run record.

Example::

    flexdae run cases/slider_crank.py --set coords=Nodal --out out/nodal --export vtu
"""

from __future__ import annotations

import inspect
import json
import time
from pathlib import Path

from flexdae.cli.common import load_case, parse_sets, progress_callback, versions
from flexdae.errors import InputError

__all__ = ["add_run_command", "cmd_run", "run_case", "summary_text"]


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


def add_run_command(subparsers) -> None:
    """Register ``run`` on an argparse subparsers object."""
    r = subparsers.add_parser(
        "run", help="run one scene and write probes.csv, results.h5, run.json"
    )
    r.add_argument("case", help="case file (cases/slider_crank.py) or module")
    r.add_argument("--set", action="append", metavar="NAME=VALUE", help="scene parameter")
    r.add_argument("--out", metavar="DIR")
    r.add_argument("--export", choices=["vtu"], help="also export deformed meshes")
    r.add_argument("--every", type=int, default=1, help="export every N-th output time")
    r.set_defaults(func=cmd_run)
