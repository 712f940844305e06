"""Experiment `predictors` (notebook 08_predictors, ours): the predictors the paper names as future baselines, and the orbit-projected target.

One folder, the whole experiment: compute.py (runs, data file), plots.py (figures, tables), prose.py (Markdown, captions), claims.py (the audit's rules).
Nothing is imported here: `compute` needs torch, and the plots, prose and claims must not.
"""
