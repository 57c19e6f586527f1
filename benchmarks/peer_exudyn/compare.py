"""Errors of slider_crank_exudyn.py runs against a reference run (numpy only).

For each run: max pointwise |probe - reference| / max |reference| over the
common output times (the runs must share ``t``), for ``mid_y_local`` (and
any further probes named with --probe), with the run's wall times.

    python compare.py --reference out/ancf32_ref.npz out/ancf4_h1e-5.npz out/ancf8_h1e-5.npz
"""

import argparse

import numpy as np


def relative_error(run: dict, ref: dict, probe: str) -> float:
    """max |run - ref| / max |ref| of one probe; the output times must match."""
    if run["t"].shape != ref["t"].shape or np.abs(run["t"] - ref["t"]).max() > 1e-12:
        raise ValueError("runs have different output times")
    return float(np.abs(run[probe] - ref[probe]).max() / np.abs(ref[probe]).max())


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--reference", required=True, help="reference .npz")
    parser.add_argument("runs", nargs="+", help="run .npz files")
    parser.add_argument(
        "--probe", action="append", default=None, help="probe(s) to compare (default mid_y_local)"
    )
    args = parser.parse_args(argv)
    probes = args.probe or ["mid_y_local"]
    ref = dict(np.load(args.reference))
    print(
        f"reference {args.reference}: {int(ref['elements'])} elements, "
        f"step {float(ref['step']):g} s, "
        + ", ".join(f"max|{p}| {np.abs(ref[p]).max():.6g}" for p in probes)
    )
    print(
        f"{'run':34s} {'el':>3s} {'step':>9s} {'solve s':>8s} "
        + " ".join(f"{p:>18s}" for p in probes)
    )
    for path in args.runs:
        run = dict(np.load(path))
        errs = " ".join(f"{relative_error(run, ref, p):18.3e}" for p in probes)
        print(
            f"{path:34s} {int(run['elements']):3d} {float(run['step']):9.3g} "
            f"{float(run['solve_wall_s']):8.3f} {errs}"
        )


if __name__ == "__main__":
    main()
