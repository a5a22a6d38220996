"""Integrators: compiled RK4 and RKF45 (Numba), and SciPy's DOP853 as an independent reference."""

from aeroharvest.integrators.driver import METHODS, Trajectory, integrate
from aeroharvest.integrators.tableaus import RK4, RKF45, TABLEAUS, Tableau

__all__ = ["METHODS", "RK4", "RKF45", "TABLEAUS", "Tableau", "Trajectory", "integrate"]
