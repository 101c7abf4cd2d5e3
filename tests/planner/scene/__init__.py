"""Scene loading, validation and the scene generators."""
