"""Visibility labels: hand cases, soundness, the building blocks, the pool."""
