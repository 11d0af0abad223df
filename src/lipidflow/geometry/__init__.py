"""Surfaces: construction, harmonics, mesh files."""
