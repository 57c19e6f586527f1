"""``flexdae modes`` and ``flexdae study slider-crank``: the paper's study.

The study is a module of the example cases (``cases/slider_crank_study.py``,
installed as ``flexdae.cases.slider_crank_study``), imported when the
command runs.

Examples::

    flexdae modes --out out/modes
    flexdae study slider-crank --quick --out out/study
"""

from __future__ import annotations

import importlib
from pathlib import Path

from flexdae.errors import InputError

__all__ = ["add_study_commands", "cmd_modes", "cmd_study"]

STUDIES = {"slider-crank": "flexdae.cases.slider_crank_study"}


def cmd_modes(args):
    study = importlib.import_module(STUDIES["slider-crank"])
    study.print_modes(Path(args.out) if args.out else None, elements=args.elements)


def cmd_study(args):
    name = args.name.replace("_", "-")
    if name not in STUDIES:
        raise InputError(f"study {args.name!r}: the available study is 'slider-crank'")
    study = importlib.import_module(STUDIES[name])
    study.run_study(Path(args.out), quick=args.quick, echo=print)


def add_study_commands(subparsers) -> None:
    """Register ``modes`` and ``study`` on an argparse subparsers object."""
    m = subparsers.add_parser("modes", help="print the paper's mode sets of the connecting rod")
    m.add_argument("--out", metavar="DIR", help="write the mode-shape figures here")
    m.add_argument("--elements", type=int, default=4)
    m.set_defaults(func=cmd_modes)
    s = subparsers.add_parser(
        "study", help="the paper's study: six coordinate sets, figures, report"
    )
    s.add_argument("name", help="slider-crank")
    s.add_argument("--out", metavar="DIR", default="out/study")
    s.add_argument("--quick", action="store_true", help="shorter runs (CI)")
    s.set_defaults(func=cmd_study)
