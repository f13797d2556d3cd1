"""Scripted experiments (the seed's studies): runs that produce figures and numbers."""
