"""Experiment `lstm_tuning` (notebook 02_collapse): the Optuna search of the vector JEPA protocol on the validation seeds.

One folder, the whole experiment: compute.py, plots.py, prose.py (no claims: a validation experiment).
Nothing is imported here: `compute` needs torch, and the plots, prose and claims must not.
"""
