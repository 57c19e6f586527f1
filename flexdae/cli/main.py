"""The ``flexdae`` parser and entry point: the command modules register their subcommands."""

from __future__ import annotations

import argparse
import logging
import signal
import sys

from flexdae.cli.compile import add_compile_command
from flexdae.cli.mesh import add_mesh_command
from flexdae.cli.replot import add_replot_command
from flexdae.cli.run import add_run_command
from flexdae.cli.stress import add_stress_command
from flexdae.cli.study import add_study_commands
from flexdae.cli.viz import add_export_commands
from flexdae.cli.workprecision import add_workprecision_command
from flexdae.errors import FlexdaeError, RunInterrupted, SweepInterrupted
from flexdae.solve import interrupts

__all__ = ["build_parser", "main"]

DESCRIPTION = (
    "Command line: ``flexdae run | modes | study | animate | plot | workprecision | stress "
    "| mesh | replot | compile``."
)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="flexdae", description=DESCRIPTION)
    sub = ap.add_subparsers(dest="command", required=True)
    add_run_command(sub)
    add_study_commands(sub)
    add_export_commands(sub)
    add_workprecision_command(sub)
    add_stress_command(sub)
    add_mesh_command(sub)
    add_replot_command(sub)
    add_compile_command(sub)
    return ap


def _show_compile_messages() -> None:
    """The equations' first-run compile says what it does (``flexdae.dae.compiled``)."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("flexdae: %(message)s"))
    log = logging.getLogger("flexdae.dae.compiled")
    log.addHandler(handler)
    log.setLevel(logging.INFO)


def main(argv=None) -> int:
    """Run a command; its exit status: 0, 2 for a flexdae error, 130 / 143 when SIGINT /
    SIGTERM stopped it (one line on stderr, no traceback; ``flexdae.solve.interrupts``)."""
    args = build_parser().parse_args(argv)
    _show_compile_messages()
    interrupts.abort_exits(
        "flexdae: aborted by a second {name}: files in progress keep their last flush"
    )
    try:
        with interrupts.sigterm_raises():
            rc = args.func(args)
    except FlexdaeError as e:
        print(f"flexdae: error: {e}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, interrupts.SignalExit) as e:
        if isinstance(e, RunInterrupted) and e.signal:
            signum = signal.Signals[e.signal]
        else:
            signum = getattr(e, "signum", signal.SIGINT)
        print(f"flexdae: {_stopped(e, signum)}", file=sys.stderr)
        return interrupts.exit_code(signum)
    return rc if isinstance(rc, int) else 0


def _stopped(exc: BaseException, signum: int) -> str:
    """The one line of a command ended by a signal."""
    if isinstance(exc, RunInterrupted | SweepInterrupted):
        return str(exc).removeprefix("simulate: ")
    name = signal.Signals(signum).name
    return f"stopped by {name} (aborted: files in progress keep their last flush)"


if __name__ == "__main__":
    sys.exit(main())
