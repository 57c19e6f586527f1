"""Command line: ``flexdae run | modes | study | animate | plot | workprecision | stress | mesh``.

One module per command group, each registering its subcommands on the
parser of ``flexdae.cli.main``; what they share is in ``flexdae.cli.common``.
The CLI is the only place that prints. It sets single-threaded BLAS for the
small systems flexdae solves (threads spinning on 2 cores made small solves
several times slower) unless the user has set the variables.
"""

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from flexdae.cli.main import build_parser, main  # noqa: E402

__all__ = ["build_parser", "main"]
