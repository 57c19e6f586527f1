"""Reduced bases of elastic bodies: mode sets, floating-frame inertia invariants, and
the elastic energies evaluated on a basis (von Karman stiffening).

``sets`` (``mode_set``, and every public name below) reads a set string and
builds the set from ``structure`` (protocol, reference conditions), ``linalg``
(K, M on the free DOFs), ``kinds`` (normal, attachment, constraint modes),
``parse``, ``foreshortening``, ``craig_bampton``, ``basis`` (``ModeSet``) and
``invariants``; ``stiffening`` evaluates elastic energies on a set.
"""
