"""Load paths, Bernstein speed profile, formation paths and the communication graph (mission node)."""
