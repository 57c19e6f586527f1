"""The package layout: the core imports no plotting library and no case; cases/ and viz/
are loaded by path from the repository, not installed.

Expected values: the rules of the README's Layout section. The
subprocess runs from an empty directory with the repository root removed
from PYTHONPATH, i.e. as an installed ``flexdae`` is used from elsewhere.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import flexdae
from flexdae.errors import InputError
from flexdae.studies import loader

PACKAGE = Path(flexdae.__file__).resolve().parent
ROOT = PACKAGE.parent
HEAVY = re.compile(r"^\s*(import|from)\s+(matplotlib|pyvista|vtk|cases|viz)\b", re.M)


def test_the_core_imports_no_plotting_library_and_no_case():
    """Only studies/plots.py may import matplotlib (inside its functions); nothing
    under flexdae/ imports pyvista, vtk, cases or viz as a module."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for m in HEAVY.finditer(path.read_text()):
            rel = path.relative_to(PACKAGE).as_posix()
            if rel == "studies/plots.py" and m.group(2) == "matplotlib" and m.group(0)[0] == " ":
                continue  # lazy, inside a function of the leaf module
            found.append(f"{rel}: {m.group(0).strip()}")
    assert found == []


def test_cases_and_viz_are_not_installed_but_load_by_path(tmp_path):
    code = textwrap.dedent(
        """
        import importlib.util
        assert importlib.util.find_spec("cases") is None, "cases is importable"
        assert importlib.util.find_spec("viz") is None, "viz is importable"
        from flexdae.studies.loader import load_case, repo_module
        sc = load_case("slider-crank")
        print(sc.__name__, sc.ROD_LENGTH)
        print(repo_module("viz.plot").plot_probes.__module__)
        """
    )
    keep = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    keep = [p for p in keep if Path(p).resolve() != ROOT]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(keep)}
    proc = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["cases.slider_crank", "0.3048", "viz.plot"]


def test_a_missing_repository_folder_is_named(monkeypatch, tmp_path):
    monkeypatch.setattr(loader, "repo_root", lambda: tmp_path)
    with pytest.raises(loader.RepoFolderError, match=r"repository's viz/ folder is not there"):
        loader.repo_folder("viz")
    monkeypatch.delitem(sys.modules, "no_such_case", raising=False)
    with pytest.raises(loader.CaseNotFoundError, match=r"cases/ folder is not there"):
        loader.load_case("no_such_case")


def test_load_case_from_a_file_and_by_name(monkeypatch):
    """By name: the repository's cases/slider_crank.py (imported as cases.slider_crank,
    or as slider_crank where a test has put cases/ itself on sys.path)."""
    monkeypatch.delitem(sys.modules, "slider_crank", raising=False)
    case_file = (ROOT / "cases" / "slider_crank.py").resolve()
    by_name = loader.load_case("slider-crank")
    assert Path(by_name.__file__).resolve() == case_file
    by_file = loader.load_case(str(case_file))
    assert by_file.__name__ == "slider_crank"  # a file is imported under its stem
    assert Path(by_file.__file__).resolve() == case_file
    monkeypatch.delitem(sys.modules, "slider_crank")
    with pytest.raises(InputError, match="does not exist"):
        loader.load_case("cases/nothing_here.py")
    with pytest.raises(InputError, match="nor a case in"):
        loader.load_case("nothing_here")
