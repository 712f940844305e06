"""Experiment `theorem` (notebook 00_theorem_check): Theorem S1 / Corollary S2 checked numerically over U(d).

One folder, the whole experiment: compute.py (the check), plots.py (its figures and table), prose.py (the closing text), claims.py.
Nothing is imported here: `compute` needs torch, and the plots, prose and claims must not.
"""
