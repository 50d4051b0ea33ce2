"""Explicit distinct-element solver for 3D rigid polyhedral blocks (sibling of solvers/dem)."""
