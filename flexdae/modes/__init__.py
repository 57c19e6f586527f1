"""Reduced bases of elastic bodies: mode sets, floating-frame inertia invariants, and
the elastic energies evaluated on a basis (von Karman stiffening)."""
