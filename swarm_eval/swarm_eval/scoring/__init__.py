"""Scoring a run: Steiner trees, the paper's ratio, diagnostics."""
