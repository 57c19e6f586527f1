"""Case modules and the repository's not-installed folders (``cases/``, ``viz/``).

flexdae installs only the ``flexdae`` package. The example cases and the
renderer live in the source checkout next to it, ``<repo>/cases`` and
``<repo>/viz``, and are loaded from there by path (``importlib``), so that
``flexdae study slider-crank`` or ``flexdae animate`` work from any directory
of an editable install without those folders being importable top-level
packages. A folder that is not there is a ``RepoFolderError`` naming it.

``load_case(spec)`` is the one way a case is found: a ``.py`` file, an
importable module name, or the name of a module in ``<repo>/cases``.
``import_case(name, file)`` finds it again in a worker process.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from pathlib import Path

import flexdae
from flexdae.errors import InputError

__all__ = [
    "CaseNotFoundError",
    "RepoFolderError",
    "import_case",
    "load_case",
    "repo_folder",
    "repo_module",
    "repo_root",
]

FOLDERS = ("cases", "viz")  # the repository's folders loaded by path
CASE_ATTRS = ("PARAMETERS", "run", "probes")  # what ``flexdae run`` needs of a case


class RepoFolderError(InputError):
    """The repository folder (``cases/`` or ``viz/``) is not next to the flexdae package."""


class CaseNotFoundError(InputError):
    """No case module of that name or file."""


def repo_root() -> Path:
    """The source checkout that holds the flexdae package (editable install)."""
    return Path(flexdae.__file__).resolve().parent.parent


def repo_folder(name: str) -> Path:
    """``<repo>/<name>`` (``cases`` or ``viz``); RepoFolderError if it is not there."""
    if name not in FOLDERS:
        raise ValueError(f"repo_folder: {name!r} is not one of {FOLDERS}")
    path = repo_root() / name
    if not (path / "__init__.py").is_file():
        raise RepoFolderError(
            f"the repository's {name}/ folder is not there: no {path / '__init__.py'}. "
            f"flexdae loads {name}/ from the source checkout next to the flexdae package; "
            "install flexdae from a clone with `pip install -e .`"
        )
    return path


def _package(name: str):
    """The repository package ``name`` (``cases`` or ``viz``), loaded by path once."""
    folder = repo_folder(name)
    module = sys.modules.get(name)
    if module is not None:
        where = Path(getattr(module, "__file__", "") or "").resolve().parent
        if where != folder.resolve():
            raise RepoFolderError(
                f"a module named {name!r} from {where} is already imported; flexdae needs "
                f"the repository's {folder}"
            )
        return module
    spec = importlib.util.spec_from_file_location(
        name, folder / "__init__.py", submodule_search_locations=[str(folder)]
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def repo_module(dotted: str):
    """A module of the repository's ``cases/`` or ``viz/``, e.g. ``"viz.animate"``.

    The package is loaded from ``<repo>/<folder>`` by path and registered
    under its own name, so that its modules' relative imports work.
    """
    top = dotted.partition(".")[0]
    _package(top)
    return importlib.import_module(dotted)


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
    """A case module from a file path, a module name or a name in ``<repo>/cases``.

    Parameters
    ----------
    spec : str
        ``cases/slider_crank.py`` (a file: imported under its stem, e.g.
        ``slider_crank``), ``mypackage.mycase`` (an importable module), or
        ``slider_crank`` / ``slider-crank`` (``<repo>/cases/slider_crank.py``,
        imported as ``cases.slider_crank``).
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
        if not path.exists():
            raise CaseNotFoundError(f"case file {spec!r} does not exist")
        module = _from_file(path.stem, path)
    else:
        name = spec.replace("-", "_")
        module = sys.modules.get(name)
        if module is None:
            try:
                module = importlib.import_module(name)
            except ImportError:
                module = _repo_case(name, spec)
    _check(module, spec, require)
    return module


def _repo_case(name: str, spec: str):
    dotted = f"cases.{name}"
    if dotted in sys.modules:
        return sys.modules[dotted]
    try:
        folder = repo_folder("cases")
    except RepoFolderError as exc:
        raise CaseNotFoundError(
            f"case {spec!r} is neither a .py file nor an importable module, and {exc}"
        ) from None
    if not (folder / f"{name}.py").is_file():
        raise CaseNotFoundError(
            f"case {spec!r} is neither a .py file nor an importable module nor a case in {folder}"
        )
    return repo_module(dotted)


def import_case(name: str, file: str | None = None):
    """The case module ``name`` again (e.g. in a worker process).

    Already imported; a module of ``<repo>/cases`` (``cases.<x>``);
    importable by name; or executed from ``file`` under ``name``.
    """
    if name in sys.modules:
        return sys.modules[name]
    if name.partition(".")[0] == "cases":
        return repo_module(name)
    try:
        return importlib.import_module(name)
    except ImportError:
        if not file or not Path(file).exists():
            raise
    return _from_file(name, Path(file))
