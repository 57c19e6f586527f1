"""One point of ``bench_mesh_scaling.py`` in its own process (its peak memory is its own).

Not meant to be run by hand. Imports flexdae and ``cases`` from whatever
``PYTHONPATH`` points to (this tree, or a copy of older code), so it uses only
what both have: the case's ``build``, ``flexdae.strip_mesh``/``write_mesh`` and
``flexdae.simulate``.

    python _mesh_point.py SPEC_JSON

SPEC_JSON keys: ``nx``, ``ny`` (quad9 cells along and across), ``coords``
("Nodal" or a mode set), ``options`` (simulate options), ``t_end``,
``repeat`` (runs after the first; 0: the first alone). Prints one JSON line: mesh
DOFs, coordinates, DAE size, the
linear solver used and the Jacobian's stored entries (``Results.stats``), set-up
time, per-step medians, steps, and the peak resident memory of the process
(``ru_maxrss``) [MB].
"""

from __future__ import annotations

import json
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

H = np.sqrt(12 * (np.pi * 6.35e-3**4 / 64) / (np.pi * 6.35e-3**2 / 4))


def main(spec: dict) -> dict:
    import flexdae as fd
    from cases import slider_crank as sc

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "strip.vtu"
        fd.write_mesh(fd.strip_mesh(sc.ROD_LENGTH, H, spec["nx"], spec["ny"], order=2), path)
        t0 = time.perf_counter()
        model = sc.build(coords=spec["coords"], rod_mesh=str(path), mass="consistent")
        setup = time.perf_counter() - t0
    rod = model.body("rod")
    t_end = spec["t_end"]
    per_step, stats = [], None
    for _ in range(1 + spec["repeat"]):  # the first: compile or load the kernels
        res = fd.simulate(model, t_end, dt_out=t_end / 20, rtol=1e-4, **spec["options"])
        stats = res.stats
        per_step.append(stats["wall_time"] / stats["steps"])
        post = stats.get("post_time", float("nan"))
    return {
        "nx": spec["nx"],
        "ny": spec["ny"],
        "mesh_dofs": 2 * rod.modes.structure.n_nodes,
        "m": rod.n_elastic,
        "N": stats["n_states"],
        "linsolver": stats["linsolver"],
        "nnz": stats["jacobian_nonzeros"],
        "setup": setup,
        # after the first run (which compiles or loads the kernels), or that one alone
        "per_step": float(np.median(per_step[1:] or per_step)),
        "steps": stats["steps"],
        "post": post,
        "maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


if __name__ == "__main__":
    print(json.dumps(main(json.loads(sys.argv[1]))), flush=True)
