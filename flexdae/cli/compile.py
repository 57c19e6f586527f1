"""``flexdae compile``: compile the equations of the installed cases ahead of time.

A scene compiles the equations of the parts it has on its first run
(``flexdae.dae.compiled``); this command does it beforehand, for CI and for
users who want every later run to start at once. Each case lists the
parameter sets whose scenes cover its parts in ``COMPILE`` (default: its
default scene); scenes with the same parts are compiled once.

Example::

    flexdae compile                  # every installed case (flexdae.cases)
    flexdae compile slider-crank --set beam_theory=exact --set coords=Nodal
"""

from __future__ import annotations

import time

from flexdae.cli.common import parse_sets
from flexdae.errors import InputError

__all__ = ["add_compile_command", "compile_cases", "installed_cases"]


def installed_cases() -> list[str]:
    """The modules of the installed example cases, ``flexdae.cases`` (those without
    ``build``, e.g. a case's sweeps, are skipped by ``compile_cases``)."""
    from flexdae.studies import loader

    return loader.installed_cases()


def compile_cases(cases=None, sets=None, report=print) -> list[dict]:
    """Compile (or load) the equations of each case's ``COMPILE`` scenes.

    Parameters
    ----------
    cases : list of str, optional
        Case names or files (default: ``installed_cases``).
    sets : dict, optional
        Parameters for one scene of each case instead of its ``COMPILE`` list.
    report : callable
        Called with one line per scene.

    Returns
    -------
    list of dict: case, parameters, parts, seconds, cached (loaded, not compiled).
    """
    from flexdae.dae import compiled
    from flexdae.dae.system import System
    from flexdae.studies.loader import load_case

    if not compiled.AVAILABLE:
        raise InputError("flexdae compile needs numba: pip install 'flexdae[fast]'")
    done, rows = set(), []
    for spec in cases or installed_cases():
        module = load_case(spec, require=())
        if not hasattr(module, "build"):
            continue
        for params in [sets] if sets else getattr(module, "COMPILE", ({},)):
            t0 = time.perf_counter()
            system = System(module.build(**params))
            have = compiled.parts(system.arrays.I)
            if have in done:
                continue
            mod = system.equations("numba")
            row = {
                "case": spec,
                "parameters": dict(params),
                "parts": compiled.describe(have),
                "seconds": time.perf_counter() - t0,
                "cached": mod.CACHED,
            }
            done.add(have)
            rows.append(row)
            what = "loaded from the cache" if mod.CACHED else "compiled"
            report(f"{spec} {params or ''}: {row['parts']}: {what} in {row['seconds']:.1f} s")
    return rows


def cmd_compile(args) -> None:
    t0 = time.perf_counter()
    rows = compile_cases(args.case or None, parse_sets(args.set) or None)
    print(f"{len(rows)} scenes in {time.perf_counter() - t0:.1f} s")


def add_compile_command(sub) -> None:
    p = sub.add_parser(
        "compile",
        help="compile the equations of the installed cases ahead of time",
        description=__doc__.split("\n\n")[1],
    )
    p.add_argument("case", nargs="*", help="case names or files (default: every installed case)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    p.set_defaults(func=cmd_compile)
