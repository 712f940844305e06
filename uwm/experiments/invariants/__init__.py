"""Experiment `invariants` (notebook 01_invariants): spectral invariants of a trained predictor under blind rollout (Fig. S1).

One folder, the whole experiment: compute.py (runs, data file), plots.py (figures, tables), prose.py (Markdown, captions), claims.py (the audit's rules).
Nothing is imported here: `compute` needs torch, and the plots, prose and claims must not.
"""
