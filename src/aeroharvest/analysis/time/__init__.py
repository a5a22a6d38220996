"""Analyses in time: simulate a case (forced or free), find the peaks and the mean powers of a run
and of its final window, the starts of
runs, the batch response of many cases, the paper's nonlinear flutter search and the hysteresis
march.
"""
