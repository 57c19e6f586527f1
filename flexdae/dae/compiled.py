"""The equations of a scene compiled by numba (optional extra ``fast``).

A scene compiles only the parts it has, and what two scenes share is compiled
once. ``parts(I)`` reads a scene's parts off its packed arrays: springs,
torsional springs, beam energies (von Karman, exact) and coordinates without
inertia (``absent.PARTS``). The kernels come in groups (``GROUPS``): the core
(bodies, points, joints), one group per part, and the entry points. For a
scene, each group becomes one generated module, and nothing is copied by hand:

1. the group's source files (``flexdae.dae.equations`` and the beam kernels of
   ``flexdae.fem``) are read and laid end to end, their imports of flexdae
   replaced by imports of the generated modules of the groups they use; where
   the scene lacks a part, the stand-ins of ``flexdae.dae.equations.absent``
   take the place of its source files;
2. that text is written once to ``<cache>/<module>.py``, the module named by
   its group, the parts it holds and a hash of the text. The text names the
   modules it imports, hashes included, so a change to a kernel renames its
   module and every module that uses it, and no other;
3. the module is imported and each function replaced by its ``numba.njit``
   form (``cache=True``: numba keeps the machine code beside the file and
   loads it in later processes; a new scene compiles its entry points and
   loads the kernels it shares with scenes compiled before). Every kernel is a
   function of its own: measured on the paper's 1N1C rod, inlining all of
   them into the four entry points took 157 s to compile against 58 s, for
   5.8 against 7.0 us per residual call.

The first time a scene's entry points are met, ``prepare`` compiles all four,
logging one line before ("compiling the equations of this scene ...") and one
after, with the time it took; ``flexdae compile`` does it ahead of time for
the installed cases.

The cache folder is ``FLEXDAE_CACHE_DIR`` if set, else ``__pycache__/scenes``
next to this file when that is writable (each installation its own cache, as
numba's own), else ``~/.cache/flexdae``. When a group's module is written, its
older versions for the same parts are removed.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import logging
import os
import sys
import tempfile
import time
import types
from pathlib import Path

import numpy as np

from flexdae.dae.equations import absent
from flexdae.dae.equations.fields import F_MASSLESS, V_KIND, ivec, sizes
from flexdae.fem.beam_energy import EXACT, VON_KARMAN
from flexdae.fem.loops import triplet_sink

log = logging.getLogger(__name__)

try:
    import numba

    AVAILABLE = True
except ImportError:  # pragma: no cover - exercised where numba is absent
    numba = None
    AVAILABLE = False

_ROOT = Path(__file__).resolve().parents[2]  # the folder holding flexdae/
_EQ = "flexdae/dae/equations/"
# group -> (its source files, the groups whose names it uses, the parts that select it)
GROUPS = {
    "core": (
        (
            "flexdae/fem/loops.py",
            _EQ + "fields.py",
            _EQ + "kinematics.py",
            _EQ + "constraints.py",
            _EQ + "inertia.py",
        ),
        (),
        (),
    ),
    "springs": ((_EQ + "springs.py",), ("core",), ("springs",)),
    "torsion": ((_EQ + "torsion.py",), ("core",), ("torsion",)),
    "beams": (
        (
            "flexdae/fem/beam_vk.py",
            "flexdae/fem/beam_exact.py",
            "flexdae/fem/beam_energy.py",
            _EQ + "beams.py",
        ),
        ("core",),
        ("beams", "von_karman", "exact"),
    ),
    "massless": ((_EQ + "massless.py",), ("core", "beams"), ("massless",)),
    "entry": (
        (_EQ + "entry.py",),
        ("core", "springs", "torsion", "beams", "massless"),
        tuple(absent.PARTS),
    ),
}
ENTRY_POINTS = ("residual", "jacobian", "scatter", "outputs", "powers")
PART_NAMES = tuple(absent.PARTS)

_modules: dict[str, types.ModuleType] = {}  # loaded generated modules, by name
_scenes: dict[frozenset, types.ModuleType] = {}  # entry modules, by parts


def parts(I: np.ndarray) -> frozenset:
    """The parts of ``absent.PARTS`` that the packed model I has."""
    ns, nt, nvk = sizes(I)[5], sizes(I)[6], sizes(I)[7]
    kinds = set(ivec(I, V_KIND).tolist())
    have = {
        "springs": ns > 0,
        "torsion": nt > 0,
        "beams": nvk > 0,
        "von_karman": VON_KARMAN in kinds,
        "exact": EXACT in kinds,
        "massless": bool(ivec(I, F_MASSLESS).any()),
    }
    return frozenset(k for k, v in have.items() if v)


def describe(have: frozenset) -> str:
    """The parts in words, for messages."""
    words = {
        "springs": "springs",
        "torsion": "torsional springs",
        "von_karman": "von Karman beams",
        "exact": "exact beams",
        "massless": "coordinates without inertia",
    }
    extra = [words[k] for k in PART_NAMES if k in have and k in words]
    return "bodies and joints" + (", " + ", ".join(extra) if extra else "")


# -- generated sources --------------------------------------------------------------------
def _read(path: str) -> str:
    return (_ROOT / path).read_text()


def _without_flexdae_imports(text: str) -> str:
    """A module's source with its imports of flexdae removed (lines kept blank)."""
    lines = text.splitlines()
    for node in ast.parse(text).body:
        if isinstance(node, ast.ImportFrom) and (
            node.module == "__future__" or (node.module or "").startswith("flexdae")
        ):
            for i in range(node.lineno - 1, node.end_lineno):
                lines[i] = ""
    return "\n".join(lines)


def _functions(text: str, names) -> str:
    """The source of the functions ``names`` of a module's source ``text``."""
    lines = text.splitlines()
    found = {
        n.name: "\n".join(lines[n.lineno - 1 : n.end_lineno])
        for n in ast.parse(text).body
        if isinstance(n, ast.FunctionDef)
    }
    return "\n\n\n".join(found[n] for n in names)


def group_source(group: str, have: frozenset, imports: dict[str, str]) -> str:
    """The text of one group's module for a scene with the parts ``have``.

    ``imports`` maps each group this one uses to the name of its module."""
    files, uses, _ = GROUPS[group]
    # the absent parts whose source files are this group's (a group without beams needs
    # no word on the theories: the beams stand-ins replace all their files)
    absent_parts = [p for p in PART_NAMES if p not in have and set(absent.PARTS[p][0]) & set(files)]
    if "beams" in absent_parts:
        absent_parts = ["beams"]
    replaced = {f for p in absent_parts for f in absent.PARTS[p][0]}
    chunks = ["import numpy as np"]
    chunks += [f"from {imports[g]} import *  # noqa: F403" for g in uses]
    for path in files:
        if path not in replaced:
            chunks.append(f"# ---- {path}\n" + _without_flexdae_imports(_read(path)))
    stand_ins = _read(_EQ + "absent.py")
    for p in absent_parts:
        chunks.append(
            f"# ---- stand-ins of the absent part {p!r} ({_EQ}absent.py)\n"
            + _functions(stand_ins, absent.PARTS[p][1])
        )
    return "\n\n\n".join(chunks) + "\n"


def cache_dir() -> Path:
    """Where the generated sources and numba's machine code live (module docstring)."""
    env = os.environ.get("FLEXDAE_CACHE_DIR")
    if env:
        return Path(env)
    here = Path(__file__).resolve().parent / "__pycache__" / "scenes"
    try:
        here.mkdir(parents=True, exist_ok=True)
        if os.access(here, os.W_OK):
            return here
    except OSError:
        pass
    return Path.home() / ".cache" / "flexdae"


def _write(group: str, have: frozenset, imports: dict) -> tuple[str, Path]:
    """The module name and file of a group for a scene, the file written if it is not
    there yet (atomically: several processes may build the same scene at once)."""
    text = group_source(group, have, imports)
    digest = hashlib.sha256(text.encode()).hexdigest()[:12]
    stem = _stem(group, have)
    name = f"{stem}_{digest}"
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.py"
    if not path.exists():
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
        for old in folder.glob(f"{stem}_*.py"):  # older kernels of the same parts
            rest = old.stem[len(stem) + 1 :]
            if old != path and len(rest) == len(digest) and "_" not in rest:
                _remove(old)
    return name, path


def _influence(group: str) -> set:
    """The parts that can change a group's text: its own and those of the groups it uses."""
    parts_ = set(GROUPS[group][2])
    for g in GROUPS[group][1]:
        parts_ |= _influence(g)
    return parts_


def _stem(group: str, have: frozenset) -> str:
    """A group's module name without its hash: the group, on or off where it is a part,
    and the other parts that shape its text (two scenes that share the name share the
    module)."""
    if group == "core":
        return "flexdae_eq_core"
    present = [p for p in PART_NAMES if p in _influence(group) and p in have]
    words = [f"flexdae_eq_{group}"]
    if group in PART_NAMES:
        words.append("on" if group in have else "off")
    words += [p for p in present if p != group]
    if len(words) == 1:
        words.append("base")
    return "_".join(words)


def _remove(path: Path) -> None:
    for f in [path, *path.parent.glob(f"__pycache__/{path.stem}.*")]:
        try:
            f.unlink()
        except OSError:
            pass


def _cached(path: Path, functions) -> bool:
    """Whether numba's cache beside ``path`` holds every one of ``functions``."""
    index = path.parent.glob(f"__pycache__/{path.stem}.*.nbi")  # stem.function-line.pyXY.nbi
    return set(functions) <= {f.name.split(".")[1].split("-")[0] for f in index}


def _load(name: str, path: Path) -> types.ModuleType:
    """Import a generated module and replace its functions by their numba forms."""
    if name in _modules:
        return _modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    for fname, fn in list(vars(mod).items()):
        if isinstance(fn, types.FunctionType) and fn.__module__ == name:
            # only the entry points are called from Python: the others need no wrapper
            # (10 % less compile time, measured on the 1N1C scene)
            opts = {} if fname in ENTRY_POINTS else {"no_cpython_wrapper": True}
            jit = numba.njit(cache=True, nogil=True, no_cfunc_wrapper=True, **opts)
            setattr(mod, fname, jit(fn))
    mod.PATH = path
    _modules[name] = mod
    return mod


def _pinned() -> dict:
    """Kernels compiled for one signature each before anything calls them.

    Called with a constant argument (a field number, a literal True or False),
    numba compiles one specialisation per value (the constant is typed as a
    literal): the field readers were compiled 28 times on the 1N1C scene, the
    exact element twice. Inlining the readers at numba's level instead cost more
    than it saved (46.6 against 36.1 s of CPU, same scene)."""
    from numba import types as t

    i1, r1, z1, r2 = t.int64[::1], t.float64[::1], t.complex128[::1], t.float64[:, ::1]
    return {
        "ivec": (i1, t.int64),
        "rvec": (i1, r1, t.int64),
        "zvec": (i1, z1, t.int64),
        "body_pattern": (i1, t.int64),
        "body_values": (i1, r1, t.int64, t.int64),
        "cr_element": (r1, t.float64, r2, t.boolean),
    }


def _pin(mod: types.ModuleType) -> None:
    """Compile the ``_pinned`` kernels that ``mod`` defines, and only those signatures."""
    for fname, sig in _pinned().items():
        fn = vars(mod).get(fname)
        if fn is not None and getattr(fn, "py_func", None) is not None:
            if fn.py_func.__module__ == mod.__name__ and not fn.signatures:
                fn.compile(sig)
                fn.disable_compile()


def module(have: frozenset) -> types.ModuleType:
    """The compiled entry points of a scene with the parts ``have`` (each compiled, or
    loaded from the cache, on its first call)."""
    if not AVAILABLE:  # pragma: no cover
        raise ImportError("numba is not installed: pip install 'flexdae[fast]'")
    if have in _scenes:
        return _scenes[have]
    names, paths = {}, {}
    for group in GROUPS:  # in dependency order
        names[group], paths[group] = _write(group, have, names)
    entry_cached = _cached(paths["entry"], ENTRY_POINTS)
    loaded = {}
    for group in GROUPS:
        loaded[group] = _load(names[group], paths[group])
        if not entry_cached:  # (cached entry points call no kernel)
            _pin(loaded[group])
    mod = loaded["entry"]
    mod.CACHED = entry_cached
    mod.PARTS = have
    _scenes[have] = mod
    return mod


def prepare(arrays, nq: int, N: int) -> types.ModuleType:
    """The compiled equations of a packed model, every entry point loaded or compiled.

    A first compile runs on two processes where the machine has two cores or more
    (``FLEXDAE_COMPILE_JOBS``, default 2; 1: one process): this one compiles the
    residual and the Jacobian while a helper process compiles the post-processing
    (``outputs``, ``powers``) into the same cache, which this one then loads.

    Parameters
    ----------
    arrays : flexdae.dae.arrays.Assembled
    nq, N : int
        Coordinates and the GGL DAE size (the index-3 DAE uses the same code).
    """
    have = parts(arrays.I)
    mod = module(have)
    if getattr(mod, "READY", False):
        return mod
    t0 = time.perf_counter()
    helper = None
    if not mod.CACHED:
        log.info(
            "compiling the equations of this scene (%s), first run only; later runs "
            "load them from %s",
            describe(have),
            mod.PATH.parent,
        )
        if _jobs() > 1:
            helper = _start_helper(arrays, nq)
    args = _example_arguments(arrays, nq, N)
    mod.residual(*args["residual"])
    mod.jacobian(*args["jacobian"])
    mod.scatter(*args["scatter"])
    if helper is not None:
        _wait(helper)
    mod.outputs(*args["outputs"])
    mod.powers(*args["powers"])
    dt = time.perf_counter() - t0
    if not mod.CACHED:
        log.info("compiled the equations of this scene in %.1f s", dt)
    mod.LOAD_TIME = dt
    mod.READY = True
    return mod


def _example_arguments(A, nq: int, N: int) -> dict:
    """Arguments of each entry point at a zero state, of the types of the real calls
    (``flexdae.dae.system``): one call compiles, or loads, the one specialisation."""
    I, R, Z = A.I, A.R, A.Z
    nc, npt = A.nc, A.npt
    f, df, ddf = np.zeros((1, nc)), np.zeros((1, nc)), np.zeros((1, nc))
    Fg, Fb = np.zeros((1, npt), dtype=complex), np.zeros((1, npt), dtype=complex)
    Y, Q = np.zeros((1, N)), np.zeros((1, nq))
    i = np.zeros(0, np.int64)
    return {
        "residual": (I, R, Z, Y, Y.copy(), f, df, Fg, Fb, True, np.empty((1, N))),
        # sinks that only count their entries (``flexdae.fem.loops``): the type of the
        # dense and of the sparse calls, without an N x N array
        "jacobian": (I, R, Z, np.zeros(N), np.zeros(N), 1.0, Fg[0], Fb[0], True, triplet_sink(0)),
        "scatter": (i, i, i, np.zeros(0), 0, np.zeros(1, np.int64), i, np.zeros(0)),
        "outputs": (I, R, Z, Q, Q.copy(), f, df, ddf, Fg, Fb, A.F_const, triplet_sink(0)),
        "powers": (I, R, Z, Q, Q.copy(), Fg, Fb),
    }


# -- a helper process for the first compile -------------------------------------------------
def _jobs() -> int:
    try:
        jobs = int(os.environ.get("FLEXDAE_COMPILE_JOBS", "2"))
    except ValueError:
        jobs = 1
    return min(jobs, os.cpu_count() or 1)


def _start_helper(A, nq: int):
    """Start ``python -m flexdae.dae.compiled FILE``: it compiles ``outputs`` and ``powers``
    of the packed model saved in FILE into the same cache. None if it cannot start."""
    import subprocess

    folder = cache_dir()
    fd_, path = tempfile.mkstemp(dir=folder, suffix=".npz")
    os.close(fd_)
    np.savez(path, I=A.I, R=A.R, Z=A.Z, F_const=A.F_const, sizes=[A.nc, A.npt, nq])
    env = dict(os.environ, FLEXDAE_CACHE_DIR=str(folder), FLEXDAE_COMPILE_JOBS="1")
    try:
        proc = subprocess.Popen(
            [sys.executable, "-m", "flexdae.dae.compiled", path],
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
    except OSError as e:  # pragma: no cover - no second process: compile here
        log.debug("no helper process for the compile (%s)", e)
        os.unlink(path)
        return None
    proc.npz = path
    return proc


def _wait(proc) -> None:
    """Wait for the helper; if it failed, this process compiles what it would have (the
    error is logged at debug level: the result is the same, only slower)."""
    try:
        err = proc.communicate()[1]
        if proc.returncode != 0:
            log.debug("the compile helper failed (%s): %s", proc.returncode, err.decode()[-2000:])
    finally:
        os.unlink(proc.npz)


class _Packed:
    """What ``_example_arguments`` reads of an Assembled, from the helper's file."""

    def __init__(self, path: str):
        with np.load(path) as d:
            self.I, self.R, self.Z, self.F_const = d["I"], d["R"], d["Z"], d["F_const"]
            self.nc, self.npt, self.nq = (int(x) for x in d["sizes"])


def _helper_main(path: str) -> None:
    A = _Packed(path)
    mod = module(parts(A.I))
    args = _example_arguments(A, A.nq, 2 * A.nq + 2 * A.nc)
    mod.outputs(*args["outputs"])
    mod.powers(*args["powers"])


if __name__ == "__main__":
    _helper_main(sys.argv[1])
