"""Trajectories, rollouts, reports, recordings and the command line."""
