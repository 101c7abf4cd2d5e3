"""The bottom of the planner: error types, geometry value types and the scene model.

Imports nothing else of the project; every other stage may import it.
"""
