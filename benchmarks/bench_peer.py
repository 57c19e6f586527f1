"""flexdae's exact beams against the peer code Exudyn (ANCF cable) on the slider-crank.

Not a test. The paper's slider-crank at 2400 rpm over 0.1 s (outputs every
1e-5 s), rod undeformed at the start. In the same run:

- the peer: ``benchmarks/peer_exudyn/slider_crank_exudyn.py`` in its own venv
  (``--peer-python``, default /work/peer-venv/bin/python; see that folder's
  README: Exudyn is never a flexdae dependency), ANCF cable 4 and 8
  elements, generalized-alpha, fixed step 1e-5 s, each run ``--repeat``
  times as its own process;
- flexdae: ``FLEXDAE_RUNS`` (exact Nodal and modal sets), each ``--repeat``
  times in this process after one warm-up run (the compiled equations loaded);

all against one reference: the peer's 32-element mesh at a step of 3.125e-7 s
(``--reference``, computed once by the peer's script; its convergence is in
the peer README: about 1e-5 of the peak), cross-checked in the table against
flexdae's exact Nodal 16 and 32.

Error: max |mid_y_local - reference| / max |reference|. Times: the median of
the repeats, the integration (flexdae: ``Results.stats["wall_time"]``; peer:
around ``SolveDynamic``) and the whole call or process.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_peer.py [--repeat 3] [--out DIR]

writes the table to ``DIR/bench_peer.txt`` (and prints it) and the figure
``DIR/bench_peer.png``: error against integration time and against the whole
call, flexdae's settings beside the peer's fixed steps. ``--replot TXT``
draws the figure from a table an earlier run wrote, without running:

    python benchmarks/bench_peer.py --replot docs/theories/bench_peer.txt --out docs/theories
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from flexdae.studies.compare import errors
from flexdae.studies.loader import load_case

HERE = Path(__file__).resolve().parent
PEER = HERE / "peer_exudyn"
BASE = {"rpm": 2400.0, "t_end": 0.1, "dt_out": 1e-5}
ORDER2 = {"max_order": 2, "rtol": 1e-4}  # A-stable BDF2: see flexdae.solve.ida, "max_order"
FLEXDAE_RUNS = {
    "exact Nodal 4 consistent": {"coords": "Nodal", "elements": 4, "mass": "consistent"},
    "exact Nodal 8 consistent": {"coords": "Nodal", "elements": 8, "mass": "consistent"},
    "exact Nodal 8 lumped": {"coords": "Nodal", "elements": 8, "mass": "lumped"},
    "exact Nodal 16 consistent": {"coords": "Nodal", "elements": 16, "mass": "consistent"},
    "exact Nodal 8 consistent, max_order 2, rtol 1e-4": {
        "coords": "Nodal",
        "elements": 8,
        "mass": "consistent",
        **ORDER2,
    },
    "exact Nodal 8 consistent, max_order 2, rtol 3e-4": {
        "coords": "Nodal",
        "elements": 8,
        "mass": "consistent",
        **ORDER2,
        "rtol": 3e-4,
    },
    "exact Nodal 8 consistent, max_order 2, rtol 5e-4": {
        "coords": "Nodal",
        "elements": 8,
        "mass": "consistent",
        **ORDER2,
        "rtol": 5e-4,
    },
    "exact Nodal 8 consistent, max_order 2, rtol 7e-4": {
        "coords": "Nodal",
        "elements": 8,
        "mass": "consistent",
        **ORDER2,
        "rtol": 7e-4,
    },
    "exact Nodal 8 lumped, max_order 2, rtol 1e-4": {
        "coords": "Nodal",
        "elements": 8,
        "mass": "lumped",
        **ORDER2,
    },
    "exact Nodal 16 consistent, max_order 2, rtol 1e-4": {
        "coords": "Nodal",
        "elements": 16,
        "mass": "consistent",
        **ORDER2,
    },
    "exact 1N1C1F (8 el)": {"coords": "1N1C1F", "elements": 8},
    "exact 2N1C3F (8 el)": {"coords": "2N1C3F", "elements": 8},
    "linear 1N1C (the paper)": {"coords": "1N1C", "beam_theory": "linear"},
}
LOWPASS_HZ = 1000.0  # errors() also low-passes; only its raw max_rel is used here
CROSS_CHECK = {"coords": "Nodal", "elements": 32, "mass": "consistent", "rtol": 1e-7}


def error(t, y, ref):
    """max |y - ref| / max |ref| (``flexdae.studies.compare.errors``: ref (t, y))."""
    return errors(t, y, ref[0], ref[1], (ref[0][0], None), LOWPASS_HZ)["max_rel"]


def peer(python, elements, step, repeat, ref):
    out = []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            f = Path(tmp) / "run.npz"
            t0 = time.perf_counter()
            subprocess.run(
                [
                    python,
                    "slider_crank_exudyn.py",
                    "--elements",
                    str(elements),
                    "--step",
                    str(step),
                    "--out",
                    str(f),
                ],
                cwd=PEER,
                check=True,
                capture_output=True,
                env={**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"},
            )
            process = time.perf_counter() - t0
            d = np.load(f)
            out.append((float(d["solve_wall_s"]), process, error(d["t"], d["mid_y_local"], ref)))
    return out


def flexdae_runs(sc, params, repeat, ref):
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = sc.run(**BASE, **{"beam_theory": "exact", **params})
        total = time.perf_counter() - t0
        y = sc.probes(r)["mid_y_local"]
        out.append((r.stats["wall_time"], total, error(r.t, y, ref), r.stats["steps"]))
    return out


def summary(name, runs):
    """(name, error, integration median, min, max, whole call or process, steps or None)."""
    a = np.array([r[:3] for r in runs])
    med = np.median(a, axis=0)
    steps = runs[0][3] if len(runs[0]) > 3 else None
    return (name, med[2], med[0], a[:, 0].min(), a[:, 0].max(), med[1], steps)


def row(s):
    """The table row of a ``summary``."""
    name, err, t, lo, hi, whole, steps = s
    return (
        f"| {name} | {100 * err:.2f} % | {t:.2f} ({lo:.2f}-{hi:.2f}) | {whole:.2f} | "
        f"{'fixed' if steps is None else steps} |"
    )


_ROW = re.compile(
    r"^\| ((?:peer|flexdae): .+?) \| ([0-9.]+) % \| ([0-9.]+) \(([0-9.]+)-([0-9.]+)\) \| "
    r"([0-9.]+) \| (fixed|\d+) \|$"
)


def read_table(path):
    """The ``summary`` tuples of a table this benchmark printed (``--out``'s
    bench_peer.txt, or its captured output), each row once."""
    out = {}
    for line in Path(path).read_text().splitlines():
        m = _ROW.match(line.strip())
        if m:
            steps = None if m[7] == "fixed" else int(m[7])
            nums = [float(m[i]) for i in range(2, 7)]
            out.setdefault(m[1], (m[1], nums[0] / 100, *nums[1:], steps))
    if not out:
        raise SystemExit(f"{path}: no rows of bench_peer's table in it")
    return list(out.values())


# -- the figure ---------------------------------------------------------------------------
# the reference's own error: the peer's 32 elements at h = 3.125e-7 s against 64 elements
# (mesh, 7.6e-6) and against h / 2 (time, 4.7e-6); peer_exudyn/README.md, "How good the
# reference is"
REFERENCE_ERROR = 1e-5
PEER_STEP = 1e-5


def describe(name):
    """What a row is: ``coordinates`` (colour), ``integrator`` (line style),
    ``elements`` (marker) and ``rtol`` of a run named in the table."""
    if name.startswith("peer: "):
        n = int(re.search(r"cable (\d+)", name)[1])
        return {
            "coordinates": "Exudyn: ANCF cable (peer)",
            "integrator": "generalized-alpha, fixed h = 1e-5 s",
            "elements": n,
            "rtol": None,
        }
    params = FLEXDAE_RUNS[name.removeprefix("flexdae: ")]
    theory = params.get("beam_theory", "exact")
    coords = params["coords"]
    if coords == "Nodal":
        coords = f"Nodal, {params.get('mass', 'lumped')} mass"
    order = params.get("max_order", 5)
    return {
        "coordinates": f"flexdae: {theory} {coords}",
        "integrator": f"IDA, BDF order {order}" + (" (its default)" if order == 5 else ""),
        "elements": params.get("elements", 4),
        "rtol": params.get("rtol", 1e-6),
    }


def figure(rows, path):
    """Error against integration time (left) and against the whole call or
    process (right), log-log: a colour per coordinate set, a line style per
    integrator, a marker per mesh; lines join a set's meshes at one rtol and its
    tolerances on one mesh (rtol labelled at the ends); the dotted level is the
    reference's own error (``REFERENCE_ERROR``)."""
    from flexdae.studies import plots

    pts = [(describe(r[0]), r) for r in rows]
    coords = list(dict.fromkeys(d["coordinates"] for d, _ in pts))
    integrators = list(dict.fromkeys(d["integrator"] for d, _ in pts))
    meshes = sorted({d["elements"] for d, _ in pts})

    def groups(by, along):
        out = {}
        for d, r in pts:
            out.setdefault(tuple(d[k] for k in by), []).append((d, r))
        return [g for g in out.values() if len({d[along] for d, _ in g}) > 1]

    lines = groups(("coordinates", "integrator", "rtol"), "elements")
    tol_lines = groups(("coordinates", "integrator", "elements"), "rtol")
    joined = {id(r) for g in lines + tol_lines for _, r in g}
    with plots.styled():
        fig, axes = plots.figure(1, 2, figsize=(12.5, 5.0), sharey=True, squeeze=True)
        for ax, col_t, xlabel in (
            (axes[0], 2, "integration time [s] (flexdae: IDA; peer: around SolveDynamic)"),
            (axes[1], 5, "whole call (flexdae) or process (peer) [s]"),
        ):
            ends = []
            for k, g in enumerate(lines + tol_lines):
                g = sorted(g, key=lambda dr: dr[1][col_t])
                d = g[0][0]
                x = [r[col_t] for _, r in g]
                y = [r[1] for _, r in g]
                c = plots.color(coords.index(d["coordinates"]))
                ax.plot(
                    x,
                    y,
                    color=c,
                    linestyle=("-", "--", ":", "-.")[integrators.index(d["integrator"]) % 4],
                    label=f"{d['coordinates']}, {d['integrator']}",
                )
                if k >= len(lines):  # a line over tolerances: rtol at its ends
                    for i in (0, len(g) - 1):
                        tol = g[i][0]["rtol"]
                        ends.append((x[i], y[i], f"rtol {plots.rtol_text(tol)}", c))
            for d, r in pts:
                ax.plot(
                    [r[col_t]],
                    [r[1]],
                    linestyle="none",
                    marker=plots.MARKERS[meshes.index(d["elements"]) % len(plots.MARKERS)],
                    color=plots.color(coords.index(d["coordinates"])),
                    markersize=6 if id(r) in joined else 7,
                    mfc="white" if "order 2" in d["integrator"] else None,
                    label=r[0],
                )
            ax.axhline(REFERENCE_ERROR, color=plots.NEUTRAL, ls=":", lw=1.4, label="reference")
            ax.set_xlabel(xlabel)
            ax.set_xlim(*plots.decade_limits([r[col_t] for r in rows]))
            ax.set_ylim(*plots.decade_limits([r[1] for r in rows] + [REFERENCE_ERROR]))
            plots.log_axes(ax)
            ax._ends = ends
        axes[0].set_ylabel("max |error| / max |reference| of mid_y_local [-]")
        axes[0].set_title("error against integration time")
        axes[1].set_title("error against the time a user waits")
        styles = ("-", "--", ":", "-.")
        legend = [
            [(plots.key_handle(linestyle="none"), "colour: coordinates", "header")]
            + [(plots.key_handle(color=plots.color(i)), c, "color") for i, c in enumerate(coords)],
            [(plots.key_handle(linestyle="none"), "line: integrator", "header")]
            + [
                (
                    plots.key_handle(
                        linestyle=styles[i % 4],
                        marker="o",
                        color="k",
                        mfc="white" if "order 2" in it else "k",
                    ),
                    it + (" (open markers)" if "order 2" in it else ""),
                    "linestyle",
                )
                for i, it in enumerate(integrators)
            ]
            + [
                (plots.key_handle(linestyle="none"), "marker: elements", "header"),
            ]
            + [
                (
                    plots.key_handle(
                        linestyle="none", marker=plots.MARKERS[i], color=plots.NEUTRAL
                    ),
                    f"{n} elements",
                    "marker",
                )
                for i, n in enumerate(meshes)
            ]
            + [
                (
                    plots.key_handle(color=plots.NEUTRAL, linestyle=":", lw=1.4),
                    f"reference's own error (~{REFERENCE_ERROR:g})",
                    "series",
                )
            ],
        ]
        plots.key_legend(
            fig, plots.columns(legend), loc="outside lower center", ncols=2, frameon=False
        )
        fig.suptitle(
            "flexdae against Exudyn: the paper's slider-crank at 2400 rpm over 0.1 s, "
            "mid-span deflection against the peer's 32-element reference"
        )
        plots.freeze_layout(fig)
        for ax in axes:
            plots.place_labels(ax, ax._ends, fontsize=7.5)
    return plots.save(fig, path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--peer-python", default="/work/peer-venv/bin/python")
    ap.add_argument("--reference", default=str(PEER / "out" / "ancf32_h3.125e-7.npz"))
    ap.add_argument(
        "--out",
        default=str(HERE / "out"),
        help="folder for bench_peer.txt (the table) and bench_peer.png (default benchmarks/out)",
    )
    ap.add_argument(
        "--replot",
        metavar="TXT",
        help="draw bench_peer.png from a table this benchmark wrote (bench_peer.txt) into "
        "--out, without running",
    )
    args = ap.parse_args()
    out = Path(args.out)
    if args.replot:
        print(f"wrote {figure(read_table(args.replot), out / 'bench_peer.png')}")
        return
    d = np.load(args.reference)
    ref = (d["t"], d["mid_y_local"])
    sc = load_case("cases/slider_crank.py")
    lines = [
        "| model | max error | integration [s] median (min-max) | whole call / process [s] "
        "| steps |",
        "|---|---|---|---|---|",
    ]
    rows = []
    if Path(args.peer_python).exists():
        for n in (4, 8):
            rows.append(
                summary(
                    f"peer: Exudyn ANCF cable {n}, h = 1e-5",
                    peer(args.peer_python, n, PEER_STEP, args.repeat, ref),
                )
            )
            lines.append(row(rows[-1]))
            print(lines[-1], flush=True)
    else:
        print(f"no peer venv at {args.peer_python}: flexdae only", file=sys.stderr)
    sc.run(**{**BASE, "t_end": 1e-3}, coords="Nodal", elements=4, beam_theory="exact")  # warm-up
    for name, params in FLEXDAE_RUNS.items():
        rows.append(summary(f"flexdae: {name}", flexdae_runs(sc, params, args.repeat, ref)))
        lines.append(row(rows[-1]))
        print(lines[-1], flush=True)
    cross = flexdae_runs(sc, CROSS_CHECK, 1, ref)[0]
    lines += [
        "",
        f"Cross-check of the reference: flexdae exact Nodal 32 consistent (rtol 1e-7) differs "
        f"from it by {100 * cross[2]:.3f} % ({cross[0]:.1f} s).",
        f"Load average at the end: {os.getloadavg()[0]:.2f} (2 cores).",
    ]
    print("\n".join(lines))
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_peer.txt").write_text("\n".join(lines) + "\n")
    print(f"wrote {out / 'bench_peer.txt'} and {figure(rows, out / 'bench_peer.png')}")


if __name__ == "__main__":
    main()
