"""Simulation: the plant's time stepping, experiments and what they record."""

from uvms_wbc.sim.free_decay import EnergyTrace, default_initial_state, free_decay

__all__ = ["EnergyTrace", "default_initial_state", "free_decay"]
