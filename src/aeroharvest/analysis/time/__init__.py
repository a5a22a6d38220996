"""Analyses in time: simulate a case, find the peaks and the mean powers of a run, the starts of
runs, the batch response of many cases, the paper's nonlinear flutter search and the hysteresis
march.
"""
