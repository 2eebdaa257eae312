"""Headless trials, sweeps over them, their results and figures."""
