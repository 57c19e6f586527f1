"""The package layout: the core imports no plotting library and no case; the repository's
cases/ and viz/ are installed as flexdae.cases and flexdae.viz.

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


def test_cases_and_viz_are_installed_as_flexdae_subpackages(tmp_path):
    """From an empty folder without the repository on the path: the cases load by name
    as flexdae.cases.*, the renderer as flexdae.viz; no top-level cases or viz."""
    code = textwrap.dedent(
        """
        import importlib.util
        assert importlib.util.find_spec("cases") is None, "cases is importable"
        assert importlib.util.find_spec("viz") is None, "viz is importable"
        from flexdae.studies.loader import case_table, load_case
        sc = load_case("slider-crank")
        print(sc.__name__, sc.ROD_LENGTH, case_table(sc, "STRESS_SWEEPS")["size"])
        import flexdae.viz.plot
        print(flexdae.viz.plot.plot_probes.__module__)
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
    assert proc.stdout.split() == [
        "flexdae.cases.slider_crank",
        "0.3048",
        "0.3048",
        "flexdae.viz.plot",
    ]


def test_pyproject_lists_every_package():
    """pyproject.toml names the packages of the wheel one by one (package-dir maps
    cases/ and viz/ into flexdae): none of flexdae/'s may be missing."""
    import tomllib

    listed = set(
        tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    )
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in PACKAGE.rglob("__init__.py")} | {
        "flexdae.cases",
        "flexdae.viz",
    }
    assert listed == found


def test_load_case_from_a_file_and_by_name(monkeypatch, tmp_path):
    """By name, and by the path of a file of the installed cases: one module,
    flexdae.cases.slider_crank. Any other file: imported under its stem."""
    case_file = (ROOT / "cases" / "slider_crank.py").resolve()
    by_name = loader.load_case("slider-crank")
    assert by_name.__name__ == "flexdae.cases.slider_crank"
    assert Path(by_name.__file__).resolve() == case_file
    assert loader.load_case(str(case_file)) is by_name
    mine = tmp_path / "my_crank.py"
    mine.write_text(case_file.read_text())
    monkeypatch.delitem(sys.modules, "my_crank", raising=False)
    by_file = loader.load_case(str(mine))
    assert by_file.__name__ == "my_crank" and by_file is not by_name
    monkeypatch.delitem(sys.modules, "my_crank")
    with pytest.raises(InputError, match="does not exist"):
        loader.load_case("cases/nothing_here.py")
    with pytest.raises(loader.CaseNotFoundError, match="nor one of the installed cases"):
        loader.load_case("nothing_here")


def test_a_case_s_tables_come_from_its_companion(tmp_path, monkeypatch):
    """case_table: the case's own table wins; else <case>_sweeps.py beside it; else None."""
    sc = loader.load_case("slider_crank")
    assert (
        loader.case_table(sc, "WORKPRECISION")
        is __import__("flexdae.cases.slider_crank_sweeps", fromlist=["x"]).WORKPRECISION
    )
    (tmp_path / "lonely.py").write_text("X = 1\n")
    (tmp_path / "paired.py").write_text("X = 1\n")
    (tmp_path / "paired_sweeps.py").write_text("STRESS_SWEEPS = {'size': 2.0}\n")
    for name in ("lonely", "paired", "paired_sweeps"):
        monkeypatch.delitem(sys.modules, name, raising=False)
    lonely = loader.load_case(str(tmp_path / "lonely.py"), require=())
    paired = loader.load_case(str(tmp_path / "paired.py"), require=())
    assert loader.case_table(lonely, "STRESS_SWEEPS") is None
    assert loader.case_table(paired, "STRESS_SWEEPS") == {"size": 2.0}
    for name in ("lonely", "paired", "paired_sweeps"):
        monkeypatch.delitem(sys.modules, name, raising=False)
