"""The example cases, installed as ``flexdae.cases`` (``flexdae run slider-crank``).

Each case module is a mechanism and its parameters: ``PARAMETERS``, ``build``,
``probes``, ``run`` (and ``COMPILE``, the scenes ``flexdae compile``
prepares). Study grids, sweeps and variants live beside it:
``<case>_sweeps.py`` (``WORKPRECISION``, ``STRESS_SWEEPS``),
``slider_crank_mesh.py``, ``slider_crank_study.py``, ``stiffening_study.py``.
"""
