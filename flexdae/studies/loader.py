"""Case modules: by file, by module name, or by the name of an installed case.

The repository's example cases (its top-level ``cases/``) are installed as
the package ``flexdae.cases`` (``pyproject.toml``'s package-dir), and its
renderer ``viz/`` as ``flexdae.viz``: ``flexdae run slider-crank``,
``flexdae study`` and ``flexdae animate`` work from any folder of a plain or
an editable install. A user's own case is a ``.py`` file anywhere or an
importable module.

``load_case(spec)`` is the one way a case is found; ``import_case(name,
file)`` finds it again in a worker process; ``case_table(module, name)``
reads a table the studies need (``WORKPRECISION``, ``STRESS_SWEEPS``) from the
case or from its companion module ``<case>_sweeps`` beside it.
"""

from __future__ import annotations

import importlib
import importlib.util
import pkgutil
import sys
from pathlib import Path

from flexdae.errors import InputError

__all__ = [
    "CASES",
    "CaseNotFoundError",
    "case_name",
    "case_table",
    "import_case",
    "installed_cases",
    "load_case",
]

CASES = "flexdae.cases"  # the installed example cases (the repository's cases/)
CASE_ATTRS = ("PARAMETERS", "run", "probes")  # what ``flexdae run`` needs of a case
COMPANION = "_sweeps"  # <case>_sweeps.py: the study grids and stress sweeps of <case>


class CaseNotFoundError(InputError):
    """No case module of that name or file."""


def _cases_package():
    return importlib.import_module(CASES)


def _cases_folder() -> Path:
    return Path(_cases_package().__file__).resolve().parent


def installed_cases() -> list[str]:
    """The modules of ``flexdae.cases`` (the example cases and their companions)."""
    return sorted(
        m.name for m in pkgutil.iter_modules(_cases_package().__path__) if m.name[0] != "_"
    )


def _from_file(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        sys.modules.pop(name, None)
        raise
    return module


def _check(module, spec: str, require) -> None:
    for attr in require:
        if not hasattr(module, attr):
            raise InputError(f"case {spec!r} does not define {attr}")


def load_case(spec: str, *, require=CASE_ATTRS):
    """A case module from a file path, a module name or the name of an installed case.

    Parameters
    ----------
    spec : str
        ``cases/slider_crank.py`` (a file: a file of the installed
        ``flexdae.cases`` is imported as ``flexdae.cases.slider_crank``, any
        other file under its stem, e.g. ``mycase``), ``slider_crank`` /
        ``slider-crank`` (the installed case ``flexdae.cases.slider_crank``),
        or ``mypackage.mycase`` (an importable module).
    require : sequence of str
        Attributes the case must define.

    Raises
    ------
    CaseNotFoundError
        If there is no such file or module.
    InputError
        If the case lacks one of ``require``.
    """
    path = Path(spec)
    if path.suffix == ".py":
        if not path.is_file():
            raise CaseNotFoundError(f"case file {spec!r} does not exist")
        if path.resolve().parent == _cases_folder():
            module = importlib.import_module(f"{CASES}.{path.stem}")
        else:
            module = _from_file(path.stem, path)
    else:
        name = spec.replace("-", "_")
        if "." not in name and name in installed_cases():
            module = importlib.import_module(f"{CASES}.{name}")
        else:
            module = sys.modules.get(name)
            if module is None:
                try:
                    module = importlib.import_module(name)
                except ImportError:
                    raise CaseNotFoundError(
                        f"case {spec!r} is neither a .py file nor an importable module nor "
                        f"one of the installed cases ({', '.join(installed_cases())})"
                    ) from None
    _check(module, spec, require)
    return module


def case_name(module) -> str:
    """The name a case goes by in messages: its module's own name (``slider_crank``
    for ``flexdae.cases.slider_crank`` and for a file ``slider_crank.py``)."""
    return module.__name__.rpartition(".")[2]


def import_case(name: str, file: str | None = None):
    """The case module ``name`` again (e.g. in a worker process).

    Already imported; importable by name (``flexdae.cases.<x>`` among them);
    or executed from ``file`` under ``name``.
    """
    if name in sys.modules:
        return sys.modules[name]
    try:
        return importlib.import_module(name)
    except ImportError:
        if not file or not Path(file).exists():
            raise
    return _from_file(name, Path(file))


def case_table(module, name: str):
    """The case's table ``name`` (``WORKPRECISION``, ``STRESS_SWEEPS``), or None.

    A case keeps its study grids and sweeps beside it, in ``<case>_sweeps.py``
    (e.g. ``cases/slider_crank_sweeps.py``); a case may also define the table
    itself, which then wins.
    """
    table = getattr(module, name, None)
    if table is not None:
        return table
    companion = _companion(module)
    return None if companion is None else getattr(companion, name, None)


def _companion(module):
    base = module.__name__ + COMPANION
    if base in sys.modules:
        return sys.modules[base]
    try:
        return importlib.import_module(base)
    except ModuleNotFoundError as exc:
        if exc.name != base:
            raise
    file = getattr(module, "__file__", None)
    beside = None if file is None else Path(file).with_name(Path(file).stem + COMPANION + ".py")
    if beside is None or not beside.is_file():
        return None
    return _from_file(base, beside)
