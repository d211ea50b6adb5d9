"""Sweeps and Monte Carlo over a scenario's keys on Dask (``ddarm sweep SPEC.yaml``):
spec.py the spec and its trials, engine.py their running, results.py the table, plots
and report, sweep.py the command's steps."""
