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
theories.png`` (error against speed). Run:

    OPENBLAS_NUM_THREADS=1 python benchmarks/theory_study.py [--quick]

``--quick`` runs two speeds of each case (minutes instead of an hour).
"""

from __future__ import annotations

import argparse
import os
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


def figure(slider, spin, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, rows, label in (
        (axes[0], slider, "crank speed [rpm]"),
        (axes[1], spin, "spin rate Os [rad/s]"),
    ):
        for name in dict.fromkeys(r[1] for r in rows):
            pts = [(r[0], r[3]) for r in rows if r[1] == name and not np.isnan(r[3])]
            if pts:
                x, e = zip(*pts)
                ax.semilogy(x, np.maximum(e, 1e-5), "o-", label=name)
        ax.set_xlabel(label)
        ax.set_ylabel("max error / peak of the converged exact model")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_title("slider-crank, mid-span deflection")
    axes[1].set_title("spin-up beam, tip deflection")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="two speeds of each case")
    ap.add_argument("--cases", default="slider,spin", help="slider, spin or both (default)")
    args = ap.parse_args()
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
    OUT.mkdir(parents=True, exist_ok=True)
    figure(slider, spin, OUT / ("theories.png" if len(cases) == 2 else f"{cases[0]}.png"))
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
    (OUT / name).write_text("\n".join(text))
    print((OUT / name).read_text())


if __name__ == "__main__":
    main()
