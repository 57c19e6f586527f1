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
NODAL8 = {"coords": "Nodal", "elements": 8, "mass": "consistent"}
# the documented accuracy setting (README, "Exact beams, fast"): the rod in the
# complete Craig-Bampton set on its pins (the span of Nodal 8), its modes above 3 kHz
# quasi-static (FlexibleBody quasi_static_above), IDA at its defaults but rtol 1e-4
QUASI_STATIC = {"coords": "CB", "elements": 8, "mass": "consistent", "quasi_static_hz": 3000.0}
SETTING = {**QUASI_STATIC, "rtol": 1e-4}
FLEXDAE_RUNS = {
    "exact Nodal 8 consistent (defaults)": NODAL8,
    "exact Nodal 8 consistent, max_order 2, rtol 7e-4": {**NODAL8, "max_order": 2, "rtol": 7e-4},
    "exact CB 8, quasi-static above 3 kHz, rtol 1e-4 (the setting)": SETTING,
    "exact CB 8, quasi-static above 3 kHz, rtol 3e-4": {**QUASI_STATIC, "rtol": 3e-4},
    "exact CB 8, quasi-static above 3 kHz (defaults: rtol 1e-6)": QUASI_STATIC,
    "exact CB 16, quasi-static above 3 kHz, rtol 1e-4": {**SETTING, "elements": 16},
    "exact 2N1C3F (8 el)": {"coords": "2N1C3F", "elements": 8},
    "linear 1N1C (the paper)": {"coords": "1N1C", "beam_theory": "linear"},
}
# whole processes (`flexdae run`), against the peer's: the defaults and the setting
PROCESS_RUNS = (
    "exact Nodal 8 consistent (defaults)",
    "exact CB 8, quasi-static above 3 kHz, rtol 1e-4 (the setting)",
)
PEER_RUNS = ((8, 1e-5), (8, 2e-5), (8, 4e-5), (4, 4e-5))  # (elements, fixed step [s])
TARGET = 0.01  # the accuracy the ratios are taken at: max mid-span error <= 1 %
TARGET_REACTIONS = 0.02  # and, for the second pair, low-passed reactions <= 2 %
LOWPASS_HZ = 1000.0  # errors() also low-passes; only its raw max_rel is used here
CROSS_CHECK = {"coords": "Nodal", "elements": 32, "mass": "consistent", "rtol": 1e-7}


PROBES = ("mid_y_local", "reaction_x_local", "reaction_y_local")


def errors_of(t, probes, ref):
    """(mid-span max error, low-passed x and y slider-pin reaction max errors), each
    relative to the reference's peak (``flexdae.studies.compare.errors``; the reactions
    low-passed at ``LOWPASS_HZ``)."""
    out = []
    for k in PROBES:
        e = errors(t, probes[k], ref["t"], ref[k], (ref["t"][0], None), LOWPASS_HZ)
        out.append(e["max_rel"] if k == "mid_y_local" else e["lp_max_rel"])
    return tuple(out)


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
                    "--dt-out",
                    str(max(step, BASE["dt_out"])),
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
            mid, rx, ry = errors_of(d["t"], d, ref)
            out.append((float(d["solve_wall_s"]), process, mid, None, rx, ry))
    return out


def flexdae_runs(sc, params, repeat, ref):
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = sc.run(**BASE, **{"beam_theory": "exact", **params})
        total = time.perf_counter() - t0
        mid, rx, ry = errors_of(r.t, sc.probes(r), ref)
        out.append((r.stats["wall_time"], total, mid, r.stats["steps"], rx, ry))
    return out


def flexdae_process(params, repeat):
    """Wall times [s] of ``flexdae run cases/slider_crank.py --set ...`` as new processes
    (what a user waits: interpreter, imports, the compiled equations loaded, build,
    integration, post-processing, the summary printed; no --out)."""
    exe = Path(sys.executable).with_name("flexdae")
    sets = []
    for k, v in {**BASE, "beam_theory": "exact", **params}.items():
        sets += ["--set", f"{k}={v}"]
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(
            [str(exe), "run", "cases/slider_crank.py", *sets],
            cwd=HERE.parent,
            check=True,
            capture_output=True,
            env={**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"},
        )
        times.append(time.perf_counter() - t0)
    return times


def summary(name, runs):
    """(name, mid-span error, integration median, min, max, whole call or process,
    steps or None, x reaction error, y reaction error)."""
    a = np.array([(r[0], r[1], r[2], r[4], r[5]) for r in runs])
    med = np.median(a, axis=0)
    return (name, med[2], med[0], a[:, 0].min(), a[:, 0].max(), med[1], runs[0][3], *med[3:])


def row(s):
    """The table row of a ``summary``."""
    name, err, t, lo, hi, whole, steps, rx, ry = s
    return (
        f"| {name} | {100 * err:.2f} % | {100 * rx:.2f} % | {100 * ry:.2f} % | "
        f"{t:.3f} ({lo:.3f}-{hi:.3f}) | {whole:.2f} | {'fixed' if steps is None else steps} |"
    )


HEADER = (
    "| model | mid-span max error | x reaction, 1 kHz low-passed | y reaction, low-passed | "
    "integration [s] median (min-max) | whole call / process [s] | steps |\n"
    "|---|---|---|---|---|---|---|"
)
_ROW = re.compile(
    r"^\| ((?:peer|flexdae): .+?) \| ([0-9.]+) % \| ([0-9.]+) % \| ([0-9.]+) % \| "
    r"([0-9.]+) \(([0-9.]+)-([0-9.]+)\) \| ([0-9.]+) \| (fixed|\d+) \|$"
)


def read_table(path):
    """The ``summary`` tuples of a table this benchmark printed (``--out``'s
    bench_peer.txt, or its captured output), each row once."""
    out = {}
    for line in Path(path).read_text().splitlines():
        m = _ROW.match(line.strip())
        if m:
            steps = None if m[9] == "fixed" else int(m[9])
            mid, rx, ry = (float(m[i]) / 100 for i in (2, 3, 4))
            t, lo, hi, whole = (float(m[i]) for i in (5, 6, 7, 8))
            out.setdefault(m[1], (m[1], mid, t, lo, hi, whole, steps, rx, ry))
    if not out:
        raise SystemExit(f"{path}: no rows of bench_peer's table in it")
    return list(out.values())


# -- the figure ---------------------------------------------------------------------------
# the reference's own error: the peer's 32 elements at h = 3.125e-7 s against 64 elements
# (mesh, 7.6e-6) and against h / 2 (time, 4.7e-6); peer_exudyn/README.md, "How good the
# reference is"
REFERENCE_ERROR = 1e-5


def describe(name):
    """What a row is: ``coordinates`` (colour), ``integrator`` (line style),
    ``elements`` (marker) and ``rtol`` of a run named in the table."""
    if name.startswith("peer: "):
        n = int(re.search(r"cable (\d+)", name)[1])
        return {
            "coordinates": "Exudyn: ANCF cable (peer)",
            "integrator": "generalized-alpha, fixed steps (h in the point's name)",
            "elements": n,
            "rtol": None,
        }
    params = FLEXDAE_RUNS[name.removeprefix("flexdae: ")]
    theory = params.get("beam_theory", "exact")
    coords = params["coords"]
    if coords == "Nodal":
        coords = f"Nodal, {params.get('mass', 'lumped')} mass"
    elif coords == "CB":
        coords = f"CB, modes above {params['quasi_static_hz'] / 1e3:g} kHz quasi-static"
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
            for d, r in pts:  # the peer's fixed steps, by its points
                if r[0].startswith("peer: "):
                    c = plots.color(coords.index(d["coordinates"]))
                    ends.append((r[col_t], r[1], r[0].split(", ", 1)[1], c))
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


# -- the spin-up beam (Kane's), Os = 10 rad/s, exact, against the peer's ANCF ---------------
SPIN = {"spin_rate": 10.0, "beam_theory": "exact", "mass": "consistent"}
SPIN_FLEXDAE = {
    "exact Nodal 10 consistent (the case's rtol 1e-5)": {**SPIN, "coords": "Nodal", "elements": 10},
    "exact 30N on 10 elements (complete), modes above 5 Hz quasi-static": {
        **SPIN,
        "coords": "30N",
        "axial_modes": "none",
        "elements": 10,
        "quasi_static_hz": 5.0,
    },
    "exact 60N on 20 elements (complete), modes above 5 Hz quasi-static": {
        **SPIN,
        "coords": "60N",
        "axial_modes": "none",
        "elements": 20,
        "quasi_static_hz": 5.0,
    },
    "exact 60N on 20 elements, modes above 5 Hz quasi-static, rtol 1e-6": {
        **SPIN,
        "coords": "60N",
        "axial_modes": "none",
        "elements": 20,
        "quasi_static_hz": 5.0,
        "rtol": 1e-6,
    },
}
SPIN_PEER = ((10, 5e-3), (10, 2e-3), (10, 1e-3), (20, 2e-3))
SPIN_REFERENCE = "spin10_e40_h2.5e-4.npz"  # the peer's 40 elements at h = 2.5e-4 s
SPIN_CHECKS = ("spin10_e40_h1.25e-4.npz", "spin10_e80_h2.5e-4.npz")  # half the step, twice the mesh


def spin_error(t, y, ref):
    """max |tip_transverse - reference| / max |reference| over the run."""
    return float(np.abs(np.interp(ref["t"], t, y) - ref["tip_transverse"]).max()) / float(
        np.abs(ref["tip_transverse"]).max()
    )


def spin_table(python, repeat) -> list[str]:
    """The spin-up rows: the peer's ANCF at fixed steps (new processes) and flexdae's
    runs (in this process, after a warm-up), against the peer's reference, whose own
    spread (half the step, twice the mesh) is printed under the table."""
    out_dir = PEER / "out"
    ref = dict(np.load(out_dir / SPIN_REFERENCE))
    lines = [
        "| spin-up, Os = 10 | max tip error | integration [s] median (min-max) | steps |",
        "|---|---|---|---|",
    ]
    for n, h in SPIN_PEER:
        runs = []
        for _ in range(repeat):
            with tempfile.TemporaryDirectory() as tmp:
                f = Path(tmp) / "run.npz"
                subprocess.run(
                    [python, "spin_up_exudyn.py", "--elements", str(n), "--step", str(h)]
                    + ["--out", str(f)],
                    cwd=PEER,
                    check=True,
                    capture_output=True,
                )
                d = np.load(f)
                runs.append(
                    (float(d["solve_wall_s"]), spin_error(d["t"], d["tip_transverse"], ref))
                )
        a = np.array(runs)
        lines.append(
            f"| peer: Exudyn ANCF cable {n}, h = {h:g} | {100 * np.median(a[:, 1]):.2f} % | "
            f"{np.median(a[:, 0]):.3f} ({a[:, 0].min():.3f}-{a[:, 0].max():.3f}) | fixed |"
        )
        print(lines[-1], flush=True)
    sc = load_case("cases/spin_up_beam.py")
    sc.run(**{**SPIN_FLEXDAE[list(SPIN_FLEXDAE)[1]], "t_end": 1.0})  # warm-up
    for name, params in SPIN_FLEXDAE.items():
        walls = []
        for _ in range(1 if params["coords"] == "Nodal" else repeat):  # Nodal: ~1 min a run
            r = sc.run(**params)
            walls.append(r.stats["wall_time"])
        err = spin_error(r.t, sc.probes(r)["tip_transverse"], ref)
        lines.append(
            f"| flexdae: {name} | {100 * err:.2f} % | {np.median(walls):.3f} "
            f"({min(walls):.3f}-{max(walls):.3f}) | {r.stats['steps']} |"
        )
        print(lines[-1], flush=True)
    spread = [
        spin_error(d["t"], d["tip_transverse"], ref)
        for d in (np.load(out_dir / f) for f in SPIN_CHECKS if (out_dir / f).exists())
    ]
    lines.append(
        f"Reference: the peer's 40 elements at h = 2.5e-4 s; its own spread against half "
        f"the step and twice the mesh: {', '.join(f'{100 * e:.3f} %' for e in spread)}."
    )
    return lines


def ratios(rows, process) -> list[str]:
    """The two ratios of issue 22, in words: flexdae's runs of ``PROCESS_RUNS`` against
    the peer's fastest fixed step that reaches ``TARGET`` on the mid-span deflection
    (and, second, the fastest that also keeps both low-passed reactions within
    ``TARGET_REACTIONS``), in integration time and in whole process (``flexdae run``
    against the peer's python process)."""
    out = []
    peers = [r for r in rows if r[0].startswith("peer: ")]
    for what, ok in (
        (f"<= {100 * TARGET:g} % mid-span", lambda r: r[1] <= TARGET),
        (
            f"<= {100 * TARGET:g} % mid-span and <= {100 * TARGET_REACTIONS:g} % reactions",
            lambda r: r[1] <= TARGET and max(r[7], r[8]) <= TARGET_REACTIONS,
        ),
    ):
        good = [r for r in peers if ok(r)]
        if not good:
            out.append(f"no peer run reached {what}: no ratios")
            continue
        best = min(good, key=lambda r: r[2])
        out.append(f"At {what}, the peer's fastest fixed step: {best[0]}.")
        for name in PROCESS_RUNS:
            mine = next(r for r in rows if r[0] == f"flexdae: {name}")
            out.append(
                f"  {name}: integration {mine[2]:.3f} s = {mine[2] / best[2]:.2f} x the peer's "
                f"{best[2]:.3f} s; whole process (flexdae run) {process[name]:.2f} s = "
                f"{process[name] / best[5]:.2f} x the peer's {best[5]:.2f} s; mid-span "
                f"{100 * mine[1]:.2f} %, reactions {100 * mine[7]:.2f} / {100 * mine[8]:.2f} %"
                + ("" if ok(mine) else " (not within the targets)")
            )
    return out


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
    ref = dict(np.load(args.reference))
    sc = load_case("cases/slider_crank.py")
    lines = HEADER.splitlines()
    rows, process = [], {}
    if Path(args.peer_python).exists():
        for n, h in PEER_RUNS:
            rows.append(
                summary(
                    f"peer: Exudyn ANCF cable {n}, h = {h:g}",
                    peer(args.peer_python, n, h, args.repeat, ref),
                )
            )
            lines.append(row(rows[-1]))
            print(lines[-1], flush=True)
    else:
        print(f"no peer venv at {args.peer_python}: flexdae only", file=sys.stderr)
    sc.run(**{**BASE, "t_end": 1e-3}, **SETTING, beam_theory="exact")  # warm-up
    for name, params in FLEXDAE_RUNS.items():
        rows.append(summary(f"flexdae: {name}", flexdae_runs(sc, params, args.repeat, ref)))
        lines.append(row(rows[-1]))
        print(lines[-1], flush=True)
    for name in PROCESS_RUNS:
        process[name] = float(np.median(flexdae_process(FLEXDAE_RUNS[name], args.repeat)))
    lines += ["", *ratios(rows, process)]
    if Path(args.peer_python).exists() and (PEER / "out" / SPIN_REFERENCE).exists():
        lines += ["", *spin_table(args.peer_python, args.repeat)]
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
