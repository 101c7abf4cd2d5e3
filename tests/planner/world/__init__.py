"""World geometry and the solids it is built from."""
