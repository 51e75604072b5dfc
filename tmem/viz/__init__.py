"""Visualisation: Rerun recordings of studies and sweeps."""
