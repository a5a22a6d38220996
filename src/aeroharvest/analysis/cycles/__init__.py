"""Limit cycles: the one shooting engine (:mod:`~aeroharvest.analysis.cycles.shooting`), what is
measured on a cycle (:mod:`~aeroharvest.analysis.cycles.measures`) and ``limit_cycle``.
"""
