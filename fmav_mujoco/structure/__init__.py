"""The lumped-parameter flexible wing: beam model, time integrators, aeroelastic coupling."""
