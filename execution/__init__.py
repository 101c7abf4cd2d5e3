"""Plan -> waypoints -> controller -> rollouts, reports, rerun recordings and the CLI."""
