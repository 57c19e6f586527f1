"""Which beam theory when: linear, von Karman and exact against a converged exact model.

Not a test. For the slider-crank over crank speeds and for Kane's spin-up beam
over spin rates, every configuration of ``SLIDER_RUNS`` / ``SPIN_RUNS`` runs
once and is compared with that speed's reference (``SLIDER_REFERENCE`` /
``SPIN_REFERENCE``: exact Nodal on a fine consistent mesh at a tight rtol):
the error is max |y - y_ref| / max |y_ref| over the run of the slider-crank's
mid-span deflection (rod frame) or the spin-up's tip deflection (hub frame);
a run that stops early (the linear spin-up diverges past the divergence
bound) is reported by its error type, without an error figure. The wall time is the IDA
integration (``Results.stats["wall_time"]``) and the whole ``run`` call.

Writes ``docs/theories/report.md`` (the tables) and ``docs/theories/
theories.png`` (error against speed; ``report_<case>.md`` and ``<case>.png``
with ``--cases`` one of them) to ``--out``. Run:

    OPENBLAS_NUM_THREADS=1 python benchmarks/theory_study.py [--quick]

``--quick`` runs two speeds of each case (minutes instead of an hour).
``--replot FILE ...`` draws the figure from the reports (or the printed log)
of earlier runs without running anything; the docs' figures are drawn so:

    python benchmarks/theory_study.py --replot docs/theories/slider_log.txt \\
        docs/theories/report_spin.md
    python benchmarks/theory_study.py --replot docs/theories/report_spin.md
"""

from __future__ import annotations

import argparse
import os
import re
import time
from pathlib import Path

import numpy as np

from flexdae.studies.compare import errors
from flexdae.studies.loader import load_case

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "theories"

SLIDER_SPEEDS = (300.0, 1200.0, 2400.0, 3600.0)
SLIDER_REFERENCE = {
    "coords": "Nodal",
    "elements": 16,
    "mass": "consistent",
    "beam_theory": "exact",
    "rtol": 1e-7,
}
SLIDER_RUNS = {
    "linear 1N1C (paper)": {"coords": "1N1C", "beam_theory": "linear"},
    "linear Nodal 8": {"coords": "Nodal", "elements": 8, "beam_theory": "linear"},
    "von Karman Nodal 8": {"coords": "Nodal", "elements": 8, "beam_theory": "von-karman"},
    "exact Nodal 8 consistent": {
        "coords": "Nodal",
        "elements": 8,
        "mass": "consistent",
        "beam_theory": "exact",
    },
    "exact Nodal 8 lumped": {"coords": "Nodal", "elements": 8, "beam_theory": "exact"},
    "exact 1N1C1F": {"coords": "1N1C1F", "elements": 8, "beam_theory": "exact"},
}
SPIN_RATES = (1.0, 2.0, 4.0, 7.0, 10.0)
SPIN_REFERENCE = {
    "coords": "Nodal",
    "elements": 20,
    "mass": "consistent",
    "beam_theory": "exact",
    "rtol": 1e-6,
}
SPIN_RUNS = {
    "linear 3N + axial": {"beam_theory": "linear"},
    "von Karman 3N + axial (default)": {},
    "von Karman Nodal 10": {"coords": "Nodal"},
    "exact 3N + axial": {"beam_theory": "exact"},
    "exact Nodal 10 lumped": {"coords": "Nodal", "beam_theory": "exact"},
}


def run(case, probe, **params):
    t0 = time.perf_counter()
    r = case.run(**params)
    return r, case.probes(r)[probe], time.perf_counter() - t0


def study(case, probe, speeds, speed_key, extra, reference, runs):
    rows = []
    for s in speeds:
        p = {speed_key: s, **extra(s)}
        r_ref, y_ref, w_ref = run(case, probe, **p, **reference)
        scale = np.abs(y_ref).max()
        print(
            f"{speed_key}={s:g}: reference {r_ref.status} {w_ref:.1f} s, peak {scale:.4g}",
            flush=True,
        )
        for name, kw in runs.items():
            try:
                r, y, w = run(case, probe, **p, **kw)
            except Exception as exc:  # noqa: BLE001 - reported in the table
                rows.append((s, name, f"{type(exc).__name__}", np.nan, np.nan, np.nan))
                print(f"  {name}: {type(exc).__name__}: {exc}", flush=True)
                continue
            err = errors(r.t, y, r_ref.t, y_ref, (r_ref.t[0], None), 1000.0)["max_rel"]
            rows.append((s, name, str(r.status), err, r.stats["wall_time"], w))
            print(
                f"  {name}: {r.status} err {err:.4f} int {r.stats['wall_time']:.2f} s "
                f"run {w:.2f} s steps {r.stats['steps']}",
                flush=True,
            )
    return rows


def table(rows, speed_label):
    lines = [
        f"| {speed_label} | model | status | max error | integration [s] | run [s] |",
        "|---|---|---|---|---|---|",
    ]
    for s, name, status, err, wi, wr in rows:
        e = "-" if np.isnan(err) else f"{100 * err:.2f} %"
        lines.append(f"| {s:g} | {name} | {status} | {e} | {wi:.2f} | {wr:.2f} |")
    return "\n".join(lines)


# -- the figure ---------------------------------------------------------------------------
THEORIES = (("linear", "linear"), ("von Karman", "von-karman"), ("exact", "exact"))
CASES = {  # rows key: (panel title, x label)
    "slider": ("slider-crank, one crank revolution: mid-span deflection", "crank speed [rpm]"),
    "spin": ("spin-up beam, Ts = 15 s, to 20 s: tip deflection", "final spin rate Os [rad/s]"),
}


def theory_and_basis(name):
    """("exact", "Nodal 8 lumped") of a run name ("exact Nodal 8 lumped"): the beam
    theory and the coordinates (a Nodal mesh without its mass is lumped, the cases'
    default; remarks in brackets dropped)."""
    for prefix, theory in THEORIES:
        if name.startswith(prefix + " "):
            rest = re.sub(r"\s*\(.*?\)", "", name[len(prefix) :]).strip()
            if rest.startswith("Nodal") and not re.search("lumped|consistent", rest):
                rest += " lumped"
            return theory, rest
    return "exact", name


def figure(cases, path):
    """Error against speed, a panel per case that has rows (``cases``: {"slider" |
    "spin": rows}); colour: the coordinates, line style: the beam theory; a run
    that stopped before its end (the linear spin-up diverges) is an x at the top."""
    from flexdae.studies import plots

    cases = {k: rows for k, rows in cases.items() if rows}
    if not cases:
        return None
    names = [r[1] for rows in cases.values() for r in rows]
    bases = list(dict.fromkeys(theory_and_basis(n)[1] for n in names))
    theories = [t for _, t in THEORIES if any(theory_and_basis(n)[0] == t for n in names)]
    with plots.styled():
        fig, axes = plots.figure(1, len(cases), figsize=(5.6 * len(cases) + 2.2, 4.2))
        stopped_any = False
        for ax, (key, rows) in zip(axes[0], cases.items()):
            title, xlabel = CASES[key]
            errs = []
            for name in dict.fromkeys(r[1] for r in rows):
                theory, basis = theory_and_basis(name)
                col = plots.color(bases.index(basis))
                pts = [(r[0], r[3]) for r in rows if r[1] == name and not np.isnan(r[3])]
                if pts:
                    x, e = zip(*pts)
                    ax.plot(
                        x, e, marker="o", color=col, linestyle=plots.linestyle(theory), label=name
                    )
                    errs += e
                stopped = [r[0] for r in rows if r[1] == name and np.isnan(r[3])]
                if stopped:
                    stopped_any = True
                    ax.plot(
                        stopped,
                        [0.95] * len(stopped),
                        linestyle="none",
                        marker="x",
                        markersize=7,
                        mew=2,
                        color=col,
                        transform=ax.get_xaxis_transform(),
                        clip_on=False,
                        label=f"{name} (stopped)",
                    )
            ax.set_yscale("log")
            ax.set_ylim(*plots.decade_limits(errs))
            plots.log_axes(ax, x=False)
            ax.set_xticks(sorted({r[0] for r in rows}))
            ax.set_title(title)
            ax.set_xlabel(xlabel)
            ax.set_ylabel("max |error| / reference peak [-]")
        groups = [
            [(plots.key_handle(linestyle="none"), "colour: coordinates", "header")]
            + [(plots.key_handle(color=plots.color(i)), b, "color") for i, b in enumerate(bases)],
            [(plots.key_handle(linestyle="none"), "line: beam theory", "header")]
            + [
                (plots.key_handle(linestyle=plots.linestyle(t)), name, "linestyle")
                for name, t in THEORIES
                if t in theories
            ],
            [(plots.key_handle(linestyle="none"), "marker", "header")]
            + [(plots.key_handle(linestyle="none", marker="o"), "max error of a run", "marker")]
            + (
                [
                    (
                        plots.key_handle(linestyle="none", marker="x", mew=2),
                        "stopped before its end (diverged)",
                        "marker",
                    )
                ]
                if stopped_any
                else []
            ),
        ]
        plots.key_legend(
            fig,
            plots.columns(groups),
            loc="outside lower center",
            ncols=len(groups),
            frameon=False,
        )
    return plots.save(fig, path)


# -- redrawing from what a run wrote -----------------------------------------------------------
_MD_ROW = re.compile(r"^\| ([0-9.]+) \| (.+?) \| (\S+) \| (-|[0-9.]+ %) \| (\S+) \| (\S+) \|$")
_LOG_SPEED = re.compile(r"^(rpm|spin_rate)=([0-9.]+): reference")
_LOG_RUN = re.compile(
    r"^  (.+?): (\S+) err ([0-9.]+) int ([0-9.]+) s run ([0-9.]+) s steps \d+$|^  (.+?): (\w+): "
)


def read_rows(path):
    """``{"slider": rows, "spin": rows}`` from a report this benchmark wrote
    (``report*.md``: its tables) or from its printed log (lines ``rpm=300:
    reference ...`` and ``  <name>: <status> err ... int ... s run ... s``)."""
    text = Path(path).read_text()
    out = {"slider": [], "spin": []}
    key = None
    for line in text.splitlines():
        if line.startswith("## Slider-crank"):
            key = "slider"
        elif line.startswith("## Spin-up"):
            key = "spin"
        m = _MD_ROW.match(line)
        if m and key:
            err = np.nan if m[4] == "-" else float(m[4][:-2]) / 100
            out[key].append((float(m[1]), m[2], m[3], err, float(m[5]), float(m[6])))
            continue
        m = _LOG_SPEED.match(line)
        if m:
            key, speed = ("slider" if m[1] == "rpm" else "spin"), float(m[2])
            continue
        m = _LOG_RUN.match(line)
        if m and key:
            if m[1]:
                out[key].append((speed, m[1], m[2], float(m[3]), float(m[4]), float(m[5])))
            else:
                out[key].append((speed, m[6], m[7], np.nan, np.nan, np.nan))
    return out


def figure_name(cases):
    present = [k for k, rows in cases.items() if rows]
    return "theories.png" if len(present) == 2 else f"{present[0]}.png"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="two speeds of each case")
    ap.add_argument("--cases", default="slider,spin", help="slider, spin or both (default)")
    ap.add_argument("--out", default=str(OUT), help=f"output folder (default {OUT})")
    ap.add_argument(
        "--replot",
        nargs="+",
        metavar="FILE",
        help="draw the figure from reports or logs of earlier runs (report*.md, its printed "
        "log) instead of running; writes theories.png, slider.png or spin.png to --out",
    )
    args = ap.parse_args()
    out = Path(args.out)
    if args.replot:
        cases = {"slider": [], "spin": []}
        for f in args.replot:
            for k, rows in read_rows(f).items():
                cases[k] += rows
        print(f"wrote {figure(cases, out / figure_name(cases))}")
        return
    cases = args.cases.split(",")
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    sc = load_case("cases/slider_crank.py")
    sp = load_case("cases/spin_up_beam.py")
    speeds = (SLIDER_SPEEDS[0], SLIDER_SPEEDS[2]) if args.quick else SLIDER_SPEEDS
    rates = (SPIN_RATES[2], SPIN_RATES[4]) if args.quick else SPIN_RATES
    # one crank revolution at every speed, outputs every 1e-5 s
    slider, spin = [], []
    if "slider" in cases:
        slider = study(
            sc,
            "mid_y_local",
            speeds,
            "rpm",
            lambda s: {"t_end": 60.0 / s, "dt_out": 1e-5},
            SLIDER_REFERENCE,
            SLIDER_RUNS,
        )
    if "spin" in cases:
        spin = study(
            sp, "tip_transverse", rates, "spin_rate", lambda s: {}, SPIN_REFERENCE, SPIN_RUNS
        )
    out.mkdir(parents=True, exist_ok=True)
    ran = {"slider": slider, "spin": spin}
    figure(ran, out / figure_name(ran))
    text = [
        "# Which beam theory when (benchmarks/theory_study.py)",
        "",
        f"Measured {time.strftime('%Y-%m-%d')} on this machine (load average "
        f"{os.getloadavg()[0]:.2f} at the end). Error: max pointwise difference from the "
        "converged exact model, over its peak.",
        "",
        f"## Slider-crank, one crank revolution (reference {SLIDER_REFERENCE})",
        "",
        table(slider, "rpm"),
        "",
        f"## Spin-up beam, Ts = 15 s, to 20 s (reference {SPIN_REFERENCE})",
        "",
        table(spin, "Os [rad/s]"),
        "",
    ]
    name = "report.md" if len(cases) == 2 else f"report_{cases[0]}.md"
    (out / name).write_text("\n".join(text))
    print((out / name).read_text())


if __name__ == "__main__":
    main()
