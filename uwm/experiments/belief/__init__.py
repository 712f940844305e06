"""Experiment `belief` (notebook 09_belief, ours): each latent against the exact posterior of a grid filter.

One folder, the whole experiment: compute.py (runs, data file), plots.py (figures, tables), prose.py (Markdown, captions), claims.py (the audit's rules).
Nothing is imported here: `compute` needs torch, and the plots, prose and claims must not.
"""
