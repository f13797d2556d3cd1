"""Validation references and cases, shared by the tests and ``fmav validate`` (one copy of every number)."""
