"""Experiment `multiverse` (notebook 07_multiverse): the claims' experiments under every reading of the paper's open choices.

One folder, the whole experiment: compute.py, plots.py, prose.py; its verdicts are the audit's (`uwm.audit.Universes`).
Nothing is imported here: `compute` needs torch, and the plots, prose and claims must not.
"""
