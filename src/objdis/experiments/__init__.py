"""Experiments and reports: a policy's evaluation written as tables and a picture (next: the paper's
tables and figures, one config each)."""
