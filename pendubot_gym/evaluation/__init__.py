"""Evaluation of pendubot policies: trajectory metrics (and, later, protocols and reports)."""
