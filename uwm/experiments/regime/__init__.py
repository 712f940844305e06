"""Experiment `regime` (notebook 11): its files import nothing here (see `uwm.experiments`)."""
