"""Trim, the wingbeat actuation map and hover controllers."""
