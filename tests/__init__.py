"""The test suite: one package per source package (planner, envs, execution)."""
