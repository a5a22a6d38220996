"""Analyses: each takes a case and settings and returns an immutable result. None of them plots."""
