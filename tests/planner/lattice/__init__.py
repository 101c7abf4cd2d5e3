"""Octree lattice and label store."""
