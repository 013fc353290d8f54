"""Geometric verification of candidate closures."""
