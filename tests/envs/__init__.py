"""PettingZoo / Gymnasium environments, physics and run-time monitoring."""
