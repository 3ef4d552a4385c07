"""Logging and figures: reads trajectories, never steers the simulation."""
