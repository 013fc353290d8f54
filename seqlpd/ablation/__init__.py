"""Ablation studies from YAML: sweeps, cached stages, engines (local, Ray) and reports."""

from seqlpd.ablation.sweep import RunSpec, Sweep, load_sweep

__all__ = ["RunSpec", "Sweep", "load_sweep"]
