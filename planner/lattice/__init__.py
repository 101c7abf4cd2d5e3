"""Visibility lattice: octree cells, face adjacency, labels with Proposition 2 inheritance."""

from planner.lattice.octree import Cell, Lattice
from planner.lattice.store import LabelStore

__all__ = ["Cell", "LabelStore", "Lattice"]
