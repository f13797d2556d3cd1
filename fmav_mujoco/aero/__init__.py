"""Aerodynamic tiers: quasi-steady blade elements (cheap) and, in later issues, the point-vortex model."""
