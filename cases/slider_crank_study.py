"""The paper's study (Shin & Yoo): six coordinate sets of the elastic rod.

``run_study(out)`` runs 1A, 1C, 1N, 1N1A, 1N1C and Nodal on the paper's data
and writes figures equivalent to the paper's Figs. 4-17 and ``report.md``:
sizes, run times, steps, peaks and RMS of every probe, the pairwise
differences the paper's findings F1-F4 speak about, and our own convergence
evidence (Nodal under mesh refinement, modal sets with more modes).

``findings(probe_runs)`` turns F1-F4 into numbers; the tests assert them.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

import flexdae as fd
from flexdae.fem.beam import shape_functions
from flexdae.studies.compare import lowpass as _lowpass

from . import slider_crank as sc

PAPER_SETS = ("1A", "1C", "1N", "1N1A", "1N1C", "Nodal")
# (figure offset, sets) for each of the paper's pairings; Figs. 6-9 deformation,
# 10-13 x reaction, 14-17 y reaction.
PAIRINGS = (
    ("F1", ("1A", "1C")),
    ("F2", ("1N", "1N1A", "1N1C")),
    ("F3", ("1C", "1N1C")),
    ("F4", ("Nodal", "1N1C")),
)
FIG_PROBES = ("mid_y_local", "reaction_x_local", "reaction_y_local")
LOWPASS_HZ = 1000.0  # below the rod's axial vibration (~2.7 kHz), above its bending (~140 Hz)
# The Nodal reaction starts at zero (undeformed rod) while the modal ones start
# at the rigid-rod value: a step that a zero-phase filter smears over ~1/cutoff
# on both sides; the filter's end effect is as wide at the last sample.
# Low-passed comparisons skip a window of this width at both ends.
STARTUP = 2e-3  # s


def lowpass(t, x, cutoff_hz=LOWPASS_HZ):
    """Zero-phase 4th-order Butterworth low-pass (``flexdae.studies.compare.lowpass``)."""
    return _lowpass(t, x, cutoff_hz)


def amplitude(x) -> float:
    return float(np.max(np.abs(x)))


def rel_diff(a, b) -> float:
    """max |a - b| relative to the amplitude of b."""
    return float(np.max(np.abs(a - b)) / amplitude(b))


def findings(runs: dict) -> dict:
    """F1-F4 as numbers from ``{set: (t, probes)}`` (same output times).

    Returns a dict of named relative differences (max |a-b| / max |b|):
    ``F1.<probe>`` 1A vs 1C; ``F2.<probe>`` the largest of 1N and 1N1A vs
    1N1C; ``F3.<probe>`` 1C vs 1N1C; ``F4.deformation`` Nodal vs 1N1C
    deformation; ``F4.lowpass.<probe>`` low-passed Nodal vs 1N1C reactions;
    ``F4.lowpass`` skips STARTUP seconds at both ends; ``F4.hf.<probe>``
    high-frequency RMS of the Nodal reactions relative to
    their amplitude.
    """
    out = {}
    ref = runs["1N1C"][1]
    t = runs["1N1C"][0]
    for p in FIG_PROBES:
        if "1A" in runs and "1C" in runs:
            out[f"F1.{p}"] = rel_diff(runs["1A"][1][p], runs["1C"][1][p])
        others = [s for s in ("1N", "1N1A") if s in runs]
        if others:
            out[f"F2.{p}"] = max(rel_diff(runs[s][1][p], ref[p]) for s in others)
        if "1C" in runs:
            out[f"F3.{p}"] = rel_diff(runs["1C"][1][p], ref[p])
    if "Nodal" in runs:
        nod = runs["Nodal"][1]
        out["F4.deformation"] = rel_diff(nod["mid_y_local"], ref["mid_y_local"])
        for p in ("reaction_x_local", "reaction_y_local"):
            out[f"F4.pointwise.{p}"] = rel_diff(nod[p], ref[p])
            w = (t >= t[0] + STARTUP) & (t <= t[-1] - STARTUP)
            out[f"F4.lowpass.{p}"] = rel_diff(lowpass(t, nod[p])[w], lowpass(t, ref[p])[w])
            hf = nod[p] - lowpass(t, nod[p])
            out[f"F4.hf.{p}"] = float(np.sqrt(np.mean(hf**2)) / amplitude(ref[p]))
    return out


def run_set(coords: str, **params):
    t0 = time.perf_counter()
    res = sc.run(coords=coords, **params)
    wall = time.perf_counter() - t0
    return res, sc.probes(res), wall


def print_modes(out: Path | None = None, *, elements: int = 4, echo=print) -> dict:
    """Each paper set of the rod: size and frequencies; Figs. 4-5 as PNG if matplotlib exists."""
    model = sc.build(elements=elements)
    beam = model.body("rod").beam
    echo(f"connecting rod: {elements} elements, L = {beam.length} m, simply supported frame")
    sets = {}
    for s in PAPER_SETS + ("4N",):
        dof = [f"{elements // 4 + 1}y"]  # the loaded node, as in the case
        ms = fd.mode_set(beam, s, attach_dofs=dof, constraint_dofs=dof)
        sets[s] = ms
        hz = ", ".join(f"{f / (2 * np.pi):.1f}" for f in ms.frequencies[:6])
        echo(f"  {s:6s} size {ms.size:3d}  modes {', '.join(ms.labels[:6])}  f [Hz]: {hz}")
    if out is not None:
        try:
            figs = mode_figures(beam, out)
            for f in figs:
                echo(f"wrote {f}")
        except ImportError:
            echo("matplotlib not installed: mode-shape figures skipped (pip install flexdae[plot])")
    return sets


def _curve(beam, u, n=20):
    """Transverse deflection along the beam from nodal DOFs via the Hermite shape functions."""
    xi = np.linspace(0, 1, n)
    S = shape_functions(xi, beam.element_length)
    xs, vs = [], []
    for e, dofs in enumerate(beam.element_dofs()):
        xs.append((e + xi) * beam.element_length)
        vs.append(S[:, 1, :] @ u[dofs])
    return np.concatenate(xs), np.concatenate(vs)


def mode_figures(beam, out: Path) -> list[Path]:
    """Figs. 4-5: the attachment (constraint) mode and the residual one, with N1."""
    from flexdae.studies import plots

    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for fig_no, kind in ((4, "A"), (5, "C")):
        plain = fd.mode_set(beam, f"1{kind}")
        resid = fd.mode_set(beam, f"1N1{kind}")
        name = "attachment" if kind == "A" else "constraint"
        with plots.styled():
            fig, ax = plots.figure(figsize=(6.4, 3.8), squeeze=True)
            for k, (ms, col, lab) in enumerate(
                ((plain, 0, plain.labels[0]), (resid, 1, resid.labels[1]))
            ):
                u = ms.Psi[:, col] / np.abs(ms.Psi[1::3, col]).max()
                x, v = _curve(beam, u)
                ax.plot(x, v, color=plots.color(k), linestyle=("-", "--")[k], label=lab)
            x, v = _curve(beam, resid.Psi[:, 0] / np.abs(resid.Psi[1::3, 0]).max())
            ax.plot(x, v, color=plots.NEUTRAL, linestyle=":", label="N1 (first normal mode)")
            ax.set_title(f"Fig. {fig_no}: {name} vs residual {name} mode (DOF 2y)")
            ax.set_xlabel("x along the rod [m]")
            ax.set_ylabel("transverse shape (normalised) [-]")
            ax.legend()
        paths.append(plots.save(fig, out / f"fig{fig_no}_{name}_modes.png"))
    return paths


def figure_number(probe: str, pairing: int) -> int:
    return 6 + 4 * FIG_PROBES.index(probe) + pairing


def run_study(out: Path, *, quick: bool = False, echo=print, convergence: bool = True) -> dict:
    """Run the six sets, write the figures and report.md into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    params = {"t_end": 0.025, "dt_out": 1e-4} if quick else {}
    runs, info = {}, {}
    for s in PAPER_SETS:
        echo(f"running {s} ...")
        res, probes, wall = run_set(s, **params)
        runs[s] = (res.t, probes)
        info[s] = {
            "size": res.bodies["rod"].Psi.shape[1],
            "wall": wall,
            "ida": res.stats["wall_time"],
            "steps": res.stats["steps"],
        }
        res.to_csv(out / f"probes_{s}.csv", probes)
        ida = res.stats["wall_time"]
        echo(f"  {s}: {info[s]['steps']} steps, IDA {ida:.2f} s, {wall:.2f} s in all")
    f = findings(runs)
    figs = []
    try:
        figs = study_figures(runs, out)
        mode_figures(sc.build().body("rod").beam, out)
    except ImportError:
        echo("matplotlib not installed: figures skipped (pip install flexdae[plot])")
    conv = convergence_study(quick=quick, echo=echo) if convergence else None
    report = write_report(out / "report.md", runs, info, f, conv, params)
    echo(f"wrote {report} and {len(figs)} figures in {out}")
    return {"runs": runs, "info": info, "findings": f, "convergence": conv}


def study_figures(runs, out: Path) -> list[Path]:
    from flexdae.viz.plot import plot_probes

    labels = {
        "mid_y_local": "mid-span local y deformation [m]",
        "reaction_x_local": "slider joint reaction, rod x [N]",
        "reaction_y_local": "slider joint reaction, rod y [N]",
    }
    paths = []
    for probe in FIG_PROBES:
        for k, (_, sets) in enumerate(PAIRINGS):
            n = figure_number(probe, k)
            p = out / f"fig{n:02d}_{probe}_{'_vs_'.join(sets)}.png"
            plot_probes(
                {s: runs[s] for s in sets},
                [probe],
                p,
                title=f"Fig. {n}: {labels[probe]}, {' vs '.join(sets)}",
            )
            paths.append(p)
    return paths


# Half a revolution: it holds the largest mid-span deflection, and the 64-element
# Nodal model (axial vibration of tens of kHz resolved by IDA) costs minutes beyond it.
T_CONVERGENCE = 0.0125  # s


def convergence_study(*, quick=False, echo=print) -> dict:
    """Nodal under refinement and modal sets with more modes, tight tolerance.

    Started quasi-statically so the Nodal models do not ring (the ringing
    would otherwise dominate their step size); compared on the peak mid-span
    deflection and the RMS of the low-passed axial reaction over the run.
    """
    params = {
        "t_end": T_CONVERGENCE,
        "dt_out": 1e-4,
        "rtol": 1e-7,
        "initial": "quasi-static",
    }
    rows = {}
    nodal = (4, 8, 16) if quick else (4, 8, 16, 32, 64)
    for n in nodal:
        rows[f"Nodal/{n}"] = _conv_row("Nodal", n, params, echo)
    for s in ("1N", "2N", "4N", "4N1C"):
        rows[f"{s}/16"] = _conv_row(s, 16, params, echo)
    return rows


def _conv_row(coords, elements, params, echo):
    res, probes, wall = run_set(coords, elements=elements, **params)
    t = res.t
    row = {
        "size": res.bodies["rod"].Psi.shape[1],
        "wall": wall,
        "steps": res.stats["steps"],
        "mid_peak": amplitude(probes["mid_y_local"]),
        "rx_lp_rms": float(np.sqrt(np.mean(lowpass(t, probes["reaction_x_local"]) ** 2))),
        "ry_lp_rms": float(np.sqrt(np.mean(lowpass(t, probes["reaction_y_local"]) ** 2))),
    }
    echo(f"  convergence {coords}/{elements}: mid peak {row['mid_peak']:.5e} m ({wall:.1f} s)")
    return row


def write_report(path: Path, runs, info, f, conv, params) -> Path:
    lines = ["# Slider-crank study (Shin & Yoo), flexdae", ""]
    lines.append(
        f"Paper's data, 2400 rpm, 4 rod elements, lumped mass, GGL, rtol 1e-6, "
        f"undeformed start; run parameters {params or 'defaults (t_end 0.1 s, dt_out 1e-5 s)'}."
    )
    lines += ["", "## Runs", ""]
    head = "| set | size | IDA [s] | run time [s] | steps |"
    sep = "|---|---|---|---|---|"
    for p in sc.PROBES:
        head += f" {p} peak | {p} RMS |"
        sep += "---|---|"
    lines += [head, sep]
    for s, (_, pr) in runs.items():
        row = (
            f"| {s} | {info[s]['size']} | {info[s]['ida']:.2f} | {info[s]['wall']:.2f} "
            f"| {info[s]['steps']} |"
        )
        for p in sc.PROBES:
            x = np.asarray(pr[p])
            row += f" {amplitude(x):.4g} | {np.sqrt(np.mean(x**2)):.4g} |"
        lines.append(row)
    lines += [
        "",
        "IDA: the integration (Results.stats['wall_time']); run time: the whole build and "
        "simulate call, with the post-processing of every output time (and, in the first run "
        "of a process, loading numba's compiled residual).",
    ]
    lines += ["", "## Findings as numbers", "", "max |a - b| / max |b|:", ""]
    lines += ["| quantity | value |", "|---|---|"]
    lines += [f"| {k} | {v:.3g} |" for k, v in f.items()]
    lines += ["", FINDINGS_TEXT]
    if conv:
        lines += [
            "",
            f"## Convergence (quasi-static start, rtol 1e-7, t_end {T_CONVERGENCE} s)",
            "",
        ]
        lines += [
            "| model | size | run time [s] | steps | mid-span peak [m] "
            "| low-passed Rx RMS [N] | low-passed Ry RMS [N] |"
        ]
        lines += ["|---|---|---|---|---|---|---|"]
        for k, r in conv.items():
            lines.append(
                f"| {k} | {r['size']} | {r['wall']:.2f} | {r['steps']} | {r['mid_peak']:.5e} | "
                f"{r['rx_lp_rms']:.4g} | {r['ry_lp_rms']:.4g} |"
            )
    path.write_text("\n".join(lines) + "\n")
    return path


FINDINGS_TEXT = """\
- F1: 1A and 1C are the same shape scaled (one static mode, the interior
  unloaded in both), so they give the same results to the integration
  tolerance.
- F2: 1N, 1N1A and 1N1C agree closely: the residual static mode adds little.
  1N1A and 1N1C span the same space, so they agree to the tolerance.
- F3: 1C alone misses the inertial (first-mode) response: it differs from 1N1C
  by tens of percent.
- F4: Nodal and 1N1C deformations agree; the Nodal reactions carry the rod's
  undamped axial vibration (excited by the undeformed start), and their
  low-passed values follow the 1N1C reactions.
"""
