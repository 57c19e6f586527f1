"""Geometric stiffening of the slider-crank's connecting rod: evidence.

The paper's rod (Shin & Yoo; ``cases/slider_crank.py``) is slender: at 2400
rpm its axial force reaches a third of its Euler load pi^2 EI / L^2 = 1.70 kN
in tension and a fifth in compression, so the linear elastic model (the
paper's) misses the coupling of axial force and bending stiffness.
``FlexibleBody(..., geometric_stiffening=True)`` (``flexdae.modes.stiffening``)
adds the von Karman strain u' + v'^2/2, its membrane part taken as the
element mean (no membrane locking of the element). This study measures, on
the peak mid-span deflection over one crank revolution:

(a) the stiffened Nodal model under mesh refinement (4, 8, 16, 32 elements);
(b) stiffened modal models on a 16-element mesh approaching that mesh's Nodal
    answer as shapes are added. A bent rod whose slider end is free axially
    shortens by int v'^2/2; a basis that cannot follow it keeps a spurious
    membrane strain that hardens bending (membrane locking, see
    ``flexdae.modes.stiffening``). The sets (``MODAL_SETS``) add to k normal modes
    the uniform stretch at the slider end's axial DOF and the foreshortening
    shapes ``F`` of the pairs of the normal modes (``flexdae.modes.sets``):
    ``1N1C(17x)1F``, ``2N1C(17x)3F``; ``3N1C(17x)3F`` keeps the pairs of N1
    and N2 only, because for the rod's (nearly sinusoidal) simply supported
    modes F(N1,N3) is a combination of the stretch, F(N1,N1) and F(N2,N2) and
    ``3N1C(17x)6F`` is singular. ``1N1C(17x)`` (no F) shows the locking, and
    ``axial_set`` (the constraint modes of every axial DOF) the full axial
    field for comparison;
(c) linear against stiffened over the crank speed: close at low speed,
    far apart at the paper's 2400 rpm (what was measured:
    ``docs/theory/beam_theories.md``).

Runs start quasi-statically (``initial="quasi-static"``, less start-up
ringing; it converges at every speed of ``SPEEDS``, 300-3600 rpm, with the
stiffening tangent) and last one revolution; the tables are in
``docs/stiffening/stiffening.md``.

Run: ``python -m flexdae.cases.stiffening_study --out docs/stiffening`` (``--quick``:
8-element sweep, fewer meshes) writes ``stiffening.md`` and
``stiffening.png``. The functions return plain dicts; the tests
(``tests/test_stiffening_cases.py``) run a small subset.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # as flexdae.cli: small systems, no BLAS threads

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import flexdae as fd  # noqa: E402

from . import slider_crank as sc  # noqa: E402

SPEEDS = (300.0, 600.0, 1200.0, 1800.0, 2400.0, 3600.0)  # rpm
MESHES = (4, 8, 16, 32)
# modal sets of (b); {tip} is the slider end's axial DOF ("17x" on 16 elements)
MODAL_SETS = ("1N1C({tip})", "1N1C({tip})1F", "2N1C({tip})3F", "3N1C({tip})3F")
RTOL = 1e-6
SAMPLES_PER_REV = 2000


def euler_load() -> float:
    """pi^2 EI / L^2 of the rod, pinned-pinned [N]."""
    sec = fd.Section.circle(sc.ROD_DIAMETER)
    return np.pi**2 * 2.0e11 * sec.second_moment / sc.ROD_LENGTH**2


def axial_set(normal: int, elements: int) -> str:
    """``normal`` normal modes plus the constraint modes of every axial DOF.

    With the rod's simply supported reference (node 1 x, y and node n y
    held) the axial DOFs 2x..nx are free; with normal modes in the set they
    become residual constraint modes: ``axial_set(2, 4) == "2N4C(2x,3x,4x,5x)"``.
    """
    dofs = ",".join(f"{k}x" for k in range(2, elements + 2))
    return f"{normal}N{elements}C({dofs})"


def peak_run(
    rpm: float,
    coords: str,
    elements: int,
    stiffening: bool,
    *,
    revolutions: float = 1.0,
    initial: str = "quasi-static",
    rtol: float = RTOL,
    keep: bool = False,
) -> dict:
    """One slider-crank run and its peaks.

    Parameters
    ----------
    rpm : float
        Crank speed [rpm].
    coords, elements : str, int
        Coordinate set and mesh of the rod (``elements`` a multiple of 4).
    stiffening : bool
        ``geometric_stiffening`` of the rod.
    revolutions : float
        Simulated crank revolutions.
    initial : {"quasi-static", "undeformed"}
        Elastic start state.
    rtol : float
    keep : bool
        Also return ``t`` and the mid-span deflection history.

    Returns
    -------
    dict
        ``mid_peak`` max |mid-span local deflection| [m]; ``axial_max``,
        ``axial_min`` extreme rod-frame x force at the slider end [N] (> 0
        tension); ``size`` number of elastic coordinates; ``wall`` [s];
        ``steps``; ``initial``; with ``keep`` also ``t`` and ``mid``.
    """
    t_rev = 60.0 / rpm
    params = {
        "rpm": float(rpm),
        "coords": coords,
        "elements": int(elements),
        "geometric_stiffening": bool(stiffening),
        "t_end": revolutions * t_rev,
        "dt_out": t_rev / SAMPLES_PER_REV,
        "rtol": rtol,
        "initial": initial,
    }
    t0 = time.perf_counter()
    res = sc.run(**params)
    wall = time.perf_counter() - t0
    pr = sc.probes(res)
    out = {
        "rpm": float(rpm),
        "coords": coords,
        "elements": int(elements),
        "stiffening": bool(stiffening),
        "initial": initial,
        "size": res.bodies["rod"].Psi.shape[1],
        "mid_peak": float(np.abs(pr["mid_y_local"]).max()),
        "axial_max": float(pr["reaction_x_local"].max()),
        "axial_min": float(pr["reaction_x_local"].min()),
        "wall": wall,
        "steps": int(res.stats["steps"]),
    }
    if keep:
        out["t"], out["mid"] = res.t, pr["mid_y_local"]
    return out


def mesh_study(meshes=MESHES, *, rpm=2400.0, echo=None) -> list[dict]:
    """(a) Stiffened Nodal rod on each mesh."""
    return [_echo(peak_run(rpm, "Nodal", n, True), echo) for n in meshes]


def modal_study(elements=16, sets=MODAL_SETS, *, rpm=2400.0, echo=None) -> list[dict]:
    """(b) Stiffened modal rods on one mesh, its Nodal answer last.

    Sets: ``sets`` with ``{tip}`` replaced by the slider end's axial DOF,
    then ``axial_set(2, elements)`` (the full axial field) and ``Nodal``.
    """
    sets = [s.format(tip=f"{elements + 1}x") for s in sets]
    sets += [axial_set(2, elements), "Nodal"]
    return [_echo(peak_run(rpm, s, elements, True), echo) for s in sets]


def speed_study(speeds=SPEEDS, *, elements=16, coords="Nodal", echo=None) -> list[dict]:
    """(c) Linear and stiffened peaks per crank speed.

    Returns one dict per speed: ``rpm``, ``initial``, ``linear`` and
    ``stiffened`` (``peak_run`` dicts with the histories ``t``, ``mid``) and
    ``gap`` = (linear - stiffened) / stiffened peak mid-span deflection.
    """
    rows = []
    for rpm in speeds:
        lin = _echo(peak_run(rpm, coords, elements, False, keep=True), echo)
        stf = _echo(peak_run(rpm, coords, elements, True, keep=True), echo)
        gap = (lin["mid_peak"] - stf["mid_peak"]) / stf["mid_peak"]
        rows.append(
            {"rpm": rpm, "initial": lin["initial"], "linear": lin, "stiffened": stf, "gap": gap}
        )
    return rows


def _echo(row: dict, echo):
    if echo is not None:
        kind = "stiffened" if row["stiffening"] else "linear"
        echo(
            f"  {row['rpm']:6.0f} rpm {row['coords'][:24]:24s} {row['elements']:3d} el "
            f"{kind:9s}: mid peak {row['mid_peak'] * 1e3:8.4f} mm  "
            f"({row['wall']:.1f} s, {row['steps']} steps)"
        )
    return row


def _label(coords: str) -> str:
    return coords.split("C(")[0] + "C(axial)" if "C(2x" in coords else coords


def report(mesh, modal, speeds, *, total_wall: float | None = None) -> str:
    """The study as markdown."""
    PE = euler_load()
    lines = ["# Geometric stiffening of the slider-crank's rod", ""]
    lines.append(
        f"One crank revolution per run, quasi-static start, GGL, "
        f"rtol {RTOL:g}, lumped mass; peak = max |mid-span local deflection|. Euler load "
        f"pi^2 EI / L^2 = {PE:.0f} N."
    )
    if mesh:
        lines += ["", "## (a) Stiffened Nodal rod under mesh refinement (2400 rpm)", ""]
        lines += [
            "| elements | size | peak [mm] | change [mm] | change ratio | axial max/min [N] "
            "| run [s] | steps |",
            "|---|---|---|---|---|---|---|---|",
        ]
        prev = change = None
        for r in mesh:
            d = ratio = ""
            if prev is not None:
                d = f"{(r['mid_peak'] - prev) * 1e3:+.4f}"
                if change:
                    ratio = f"{(r['mid_peak'] - prev) / change:.2f}"
                change = r["mid_peak"] - prev
            lines.append(
                f"| {r['elements']} | {r['size']} | {r['mid_peak'] * 1e3:.4f} | {d} | {ratio} | "
                f"{r['axial_max']:.0f} / {r['axial_min']:.0f} | {r['wall']:.1f} | {r['steps']} |"
            )
            prev = r["mid_peak"]
        lines.append("")
        lines.append("change ratio: this change over the previous one (0.25 for h^2 convergence).")
    if modal:
        ref = modal[-1]["mid_peak"]
        n = modal[-1]["elements"]
        lines += ["", f"## (b) Stiffened modal rods on {n} elements (2400 rpm)", ""]
        lines += [
            "| set | size | peak [mm] | vs Nodal | run [s] | steps |",
            "|---|---|---|---|---|---|",
        ]
        for r in modal:
            lines.append(
                f"| {_label(r['coords'])} | {r['size']} | {r['mid_peak'] * 1e3:.4f} | "
                f"{(r['mid_peak'] - ref) / ref:+.2%} | {r['wall']:.1f} | {r['steps']} |"
            )
        lines.append("")
        lines.append(
            "C(axial): the constraint modes of every axial DOF (2x..nx). F: foreshortening "
            "shapes of the pairs of normal modes. 1N1C(nx) has one uniform axial stretch "
            "only: it cannot follow the foreshortening int v'^2/2 of the bent rod, whose "
            "membrane strain then hardens bending (locking)."
        )
    if speeds:
        e = speeds[0]["linear"]["elements"]
        c = speeds[0]["linear"]["coords"]
        lines += ["", f"## (c) Linear against stiffened over crank speed ({c}, {e} elements)", ""]
        lines += [
            "| rpm | start | linear peak [mm] | stiffened peak [mm] | gap | axial max/min "
            "(stiffened) / Euler | run lin/stf [s] |",
            "|---|---|---|---|---|---|---|",
        ]
        for r in speeds:
            lin, stf = r["linear"], r["stiffened"]
            lines.append(
                f"| {r['rpm']:.0f} | {r['initial']} | {lin['mid_peak'] * 1e3:.4f} | "
                f"{stf['mid_peak'] * 1e3:.4f} | {r['gap']:+.1%} | "
                f"{stf['axial_max'] / PE:.2f} / {stf['axial_min'] / PE:.2f} | "
                f"{lin['wall']:.1f} / {stf['wall']:.1f} |"
            )
        lines.append("")
        lines.append("gap = (linear - stiffened) / stiffened peak.")
    if total_wall is not None:
        lines += ["", f"Total run time {total_wall:.0f} s."]
    return "\n".join(lines) + "\n"


def figure(path: Path, speeds, history=None) -> Path:
    """Peaks against speed and, if given, the 2400 rpm histories (PNG); line style
    per beam theory (linear dotted, von Karman dashed), flexdae's figure style."""
    from flexdae.studies import plots

    kinds = (
        ("linear", "linear", "linear", 0, "o"),
        ("stiffened", "von-karman", "von Karman", 1, "s"),
    )
    with plots.styled():
        fig, axes = plots.figure(
            1, 2 if history else 1, figsize=(11 if history else 6, 4.2), squeeze=False
        )
        axes = axes[0]
        rpm = [r["rpm"] for r in speeds]
        for key, theory, name, c, mk in kinds:
            axes[0].plot(
                rpm,
                [r[key]["mid_peak"] * 1e3 for r in speeds],
                marker=mk,
                color=plots.color(c),
                linestyle=plots.linestyle(theory),
                label=name,
            )
        axes[0].set(
            xlabel="crank speed [rpm]", ylabel="peak mid-span deflection [mm]", yscale="log"
        )
        plots.log_axes(axes[0], x=False)
        axes[0].set_title("peak over one revolution")
        axes[0].legend()
        if history:
            for key, theory, name, c, _ in kinds:
                if key in history:
                    t, y = history[key]
                    axes[1].plot(
                        t * 1e3,
                        y * 1e3,
                        color=plots.color(c),
                        linestyle=plots.linestyle(theory),
                        label=name,
                    )
            axes[1].set(xlabel="t [ms]", ylabel="mid-span local deflection [mm]")
            axes[1].set_title("2400 rpm")
            axes[1].legend()
    return plots.save(fig, path)


def run_study(out: Path, *, quick: bool = False, echo=print) -> dict:
    """Run (a), (b), (c); write ``stiffening.md`` and ``stiffening.png`` to ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    echo("(a) stiffened Nodal, mesh refinement")
    mesh = mesh_study(MESHES[:3] if quick else MESHES, echo=echo)
    echo("(b) stiffened modal sets")
    modal = modal_study(8 if quick else 16, echo=echo)
    echo("(c) linear vs stiffened over speed")
    elements = 8 if quick else 16
    speeds = speed_study(SPEEDS, elements=elements, echo=echo)
    history = {
        kind: (r[kind]["t"], r[kind]["mid"])
        for r in speeds
        if r["rpm"] == 2400.0
        for kind in ("linear", "stiffened")
    }
    total = time.perf_counter() - t0
    md = out / "stiffening.md"
    md.write_text(report(mesh, modal, speeds, total_wall=total))
    png = figure(out / "stiffening.png", speeds, history)
    echo(f"wrote {md} and {png} ({total:.0f} s)")
    return {"mesh": mesh, "modal": modal, "speeds": speeds, "report": md, "figure": png}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/stiffening", help="output folder")
    ap.add_argument("--quick", action="store_true", help="8-element sweep, meshes 4-16")
    args = ap.parse_args(argv)
    run_study(Path(args.out), quick=args.quick)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
