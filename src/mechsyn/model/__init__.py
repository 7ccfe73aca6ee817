"""Immutable numeric models built from validated specs (numpy arrays, SI units, radians)."""
