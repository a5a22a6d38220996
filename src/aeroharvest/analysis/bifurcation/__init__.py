"""Bifurcations: one parameter of a case as an axis (families), Hopf points and their type, branches
of cycles by continuation with their bifurcations, and two-parameter Hopf boundaries.
"""
