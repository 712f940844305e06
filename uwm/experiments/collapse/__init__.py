"""Experiment `collapse` (notebook 02_collapse): the collapse dashboard and the anti-collapse sweep (Fig. S2, Table S1).

One folder, the whole experiment: compute.py (runs, data file), plots.py (figures, tables), prose.py (Markdown, captions), claims.py (the audit's rules).
Nothing is imported here: `compute` needs torch, and the plots, prose and claims must not.
"""
