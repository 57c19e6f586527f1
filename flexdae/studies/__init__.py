"""Studies above the core: they import flexdae, flexdae never imports them.

* ``workprecision``: error against cost over a grid of runs of one case;
* ``stress``: one-at-a-time sweeps to the extremes, every point's outcome
  recorded;

and what they share: ``loader`` (case modules: the installed ``flexdae.cases``
by name, any file by path), ``runner`` (how points run: in-process, in a
process pool or on Dask; one process per point with a wall-time limit),
``grid`` (parameter grids), ``compare`` (errors against a reference, the
low-pass), ``io`` (probe CSV files), ``journal`` (the finished points on disk,
to resume a study) and ``plots`` (their figures; the only
module here that imports matplotlib, inside its functions). What a study
needs of a case (its grid, its sweeps) the case declares beside it, in
``<case>_sweeps.py`` (``WORKPRECISION``, ``STRESS_SWEEPS``; ``loader.case_table``).
"""
