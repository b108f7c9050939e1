"""Per-UAV backstepping path following and gamma coordination over a communication graph."""
