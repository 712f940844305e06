"""Experiment `action_binding` (notebook 05_action_binding): ‖H1‖/‖H0‖, the action-control battery and the hidden-velocity indicator (Fig. 2, Tables 1 and 2).

One folder, the whole experiment: compute.py (runs, data file), plots.py (figures, tables), prose.py (Markdown, captions), claims.py (the audit's rules).
Nothing is imported here: `compute` needs torch, and the plots, prose and claims must not.
"""
