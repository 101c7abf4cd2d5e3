"""Tests of the planner: one package per stage, the refinement loop and the plan validator."""
