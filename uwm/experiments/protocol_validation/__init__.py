"""Experiment `protocol_validation` (notebook 07_multiverse): the default filter tying, chosen on the validation seeds.

One folder, the whole experiment: compute.py, plots.py, prose.py (no claims: a validation experiment).
Nothing is imported here: `compute` needs torch, and the plots, prose and claims must not.
"""
