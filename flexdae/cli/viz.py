"""``flexdae animate`` and ``flexdae plot``: the command-line side of ``viz``.

``flexdae.cli.main.build_parser`` calls ``add_export_commands(subparsers)``.
The renderer is the repository's ``viz/``, installed as ``flexdae.viz`` and
imported when a command runs. Nothing here imports pyvista, meshio or
matplotlib until then, so ``flexdae run`` pays for none of them.

Examples::

    flexdae run cases/slider_crank.py --set coords=Nodal --out out/nodal --export vtu
    flexdae animate out/nodal --out nodal.mp4 --every 5
    flexdae animate out/nodal --side-by-side out/1n1c --labels Nodal 1N1C --out cmp.mp4
    flexdae animate out/nodal/results.h5 --case cases/slider_crank.py --out nodal.gif
    flexdae animate out/nodal --frame 40 --out frame40.png
    flexdae plot out/nodal/probes.csv out/1n1c/probes.csv --probe mid_y_local --out fig.png
"""

from __future__ import annotations

import importlib
import json
from pathlib import Path

from flexdae.cli.common import load_case, parse_sets
from flexdae.errors import InputError
from flexdae.studies.loader import case_name

__all__ = ["add_export_commands", "cmd_animate", "cmd_plot"]


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError(f"--size {text!r}: write WIDTHxHEIGHT, e.g. 1280x720") from None
    if w < 16 or h < 16:
        raise InputError(f"--size {text!r}: at least 16x16 pixels")
    return w, h


def _case_drawing(args, source):
    """(beams, geometry) from --case for .h5 sources; (None, None) without --case."""
    if not args.case:
        return None, None
    from flexdae.post.export import case_drawing
    from flexdae.scene import resolve

    module = load_case(args.case)
    params = {}
    src = Path(source)
    run_json = (src if src.is_dir() else src.parent) / "run.json"
    if run_json.exists():
        params = dict(json.loads(run_json.read_text()).get("parameters", {}))
    params.update(parse_sets(args.set))
    return case_drawing(module, resolve(module.PARAMETERS, params, case_name(module)))


def _default_out(source) -> Path:
    src = Path(source)
    return src / "animation.mp4" if src.is_dir() else src.with_suffix(".mp4")


def cmd_animate(args):
    viz_animate = importlib.import_module("flexdae.viz.animate")
    animate, render_frame = viz_animate.animate, viz_animate.render_frame
    beams, geometry = _case_drawing(args, args.source)
    out = Path(args.out) if args.out else _default_out(args.source)
    field = None if args.field.lower() == "none" else args.field
    common = dict(
        field=field,
        magnify=args.magnify,
        every=args.every,
        side_by_side=args.side_by_side,
        window_size=_size(args.size),
        labels=args.labels,
        beams=beams,
        geometry=geometry,
        multi_samples=args.multi_samples,
    )
    if out.suffix.lower() == ".png":
        # --frame counts output times of the source unless --every is given; the
        # animation's default frame budget must not re-number them
        common["every"] = args.every or 1
        render_frame(args.source, args.frame or 0, out, **common)
    else:
        if args.frame is not None and args.frame != 0:
            raise InputError("--frame selects a single image: give --out FILE.png")
        animate(args.source, out, fps=args.fps, **common)
    print(f"wrote {out}")


def cmd_plot(args):
    from flexdae.studies.io import read_probes_csv

    plot_probes = importlib.import_module("flexdae.viz.plot").plot_probes

    paths = [Path(p) for p in args.csv]
    labels = args.labels or [p.parent.name or p.stem for p in paths]
    if len(labels) != len(paths):
        raise InputError(f"--labels: {len(labels)} labels for {len(paths)} files")
    if len(set(labels)) != len(labels):
        labels = [str(p) for p in paths]
    runs = {lab: read_probes_csv(p) for lab, p in zip(labels, paths)}
    probes = args.probe
    if not probes:
        common = set.intersection(*(set(v) for _, v in runs.values()))
        probes = [p for p in next(iter(runs.values()))[1] if p in common]
    out = plot_probes(runs, probes, args.out, title=args.title)
    print(f"wrote {out}")


def add_export_commands(subparsers) -> None:
    """Register ``animate`` and ``plot`` on an argparse subparsers object."""
    a = subparsers.add_parser(
        "animate",
        help="render an exported run (.pvd, folder or results.h5) to .mp4/.gif/.png",
        description="Off-screen animation: flexible bodies as tubes coloured by FIELD, "
        "rigid bodies and ground in grey, deformation magnified.",
    )
    a.add_argument("source", help=".pvd file, a folder holding one, or a results.h5")
    a.add_argument(
        "--out", metavar="FILE", help=".mp4, .gif or .png (default SOURCE/animation.mp4)"
    )
    a.add_argument(
        "--field",
        default="auto",
        help="cell or point array to colour by (max_bending_stress, axial_force, "
        "bending_moment_start, von_mises, displacement, velocity, ...; 'none': one colour; "
        "default 'auto': max_bending_stress of beams, von_mises of mesh bodies)",
    )
    a.add_argument("--magnify", type=float, help="deformation magnification (default: auto)")
    a.add_argument(
        "--every", type=int, default=None, help="draw every N-th time (default: at most 600 frames)"
    )
    a.add_argument("--fps", type=float, default=30.0)
    a.add_argument("--side-by-side", metavar="SOURCE2", help="a second run, drawn to the right")
    a.add_argument("--labels", nargs="+", metavar="LABEL", help="titles of the runs")
    a.add_argument("--size", default="1280x720", help="WIDTHxHEIGHT in pixels")
    a.add_argument(
        "--multi-samples", type=int, default=0, help="anti-aliasing samples (0: off, fastest)"
    )
    a.add_argument("--frame", type=int, default=None, help="frame index for a .png output")
    a.add_argument(
        "--case", help="case of a results.h5 source (for stresses and rigid-body geometry)"
    )
    a.add_argument("--set", action="append", metavar="NAME=VALUE", help="case parameter")
    a.set_defaults(func=cmd_animate)

    p = subparsers.add_parser(
        "plot",
        help="plot probes of one or more probes.csv files over time",
        description="One subplot per probe, one line per file.",
    )
    p.add_argument("csv", nargs="+", help="probes.csv files (column t first)")
    p.add_argument(
        "--probe", action="append", metavar="NAME", help="probe to plot (repeat; default all)"
    )
    p.add_argument("--out", required=True, metavar="FILE", help="figure file (.png, .pdf, .svg)")
    p.add_argument("--title")
    p.add_argument("--labels", nargs="+", metavar="LABEL", help="legend labels, one per file")
    p.set_defaults(func=cmd_plot)
