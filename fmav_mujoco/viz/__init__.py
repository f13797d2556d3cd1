"""Flight logs, rerun recordings and matplotlib plots (imports the model, never the other way round)."""
