"""``flexdae replot``: redraw a study's figures from the files it wrote.

``flexdae.cli.main.build_parser`` calls ``add_replot_command(subparsers)``.

Examples::

    flexdae replot docs/workprecision          # wp_<probe>.png from workprecision.csv/.md
    flexdae replot docs/mesh/four_bar_plate --probes A_x_local,P_y_local
    flexdae replot docs/stress docs/stress_theories   # stress.png from stress.csv
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["add_replot_command", "cmd_replot"]


def cmd_replot(args) -> None:
    from flexdae.cli.common import parse_list
    from flexdae.studies.plots import replot

    probes = parse_list(args.probes) if args.probes else None
    for folder in args.folders:
        paths = replot(Path(folder), probes)
        print(f"wrote {', '.join(str(p) for p in paths)}")


def add_replot_command(subparsers) -> None:
    """Register ``replot`` on an argparse subparsers object."""
    r = subparsers.add_parser(
        "replot",
        help="redraw the figures of a workprecision or stress folder from its CSV",
        description=(
            "Redraw the figures of folders written by `flexdae workprecision` "
            "(workprecision.csv and .md -> wp_<probe>.png) or `flexdae stress` (stress.csv "
            "-> stress.png) with the current figure style; the numbers are the study's own, "
            "nothing is run again."
        ),
    )
    r.add_argument("folders", nargs="+", metavar="DIR", help="a study's output folder")
    r.add_argument("--probes", metavar="LIST", help="work-precision figures of these probes only")
    r.set_defaults(func=cmd_replot)
