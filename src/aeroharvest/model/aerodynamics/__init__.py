"""Aerodynamic models: quasi-steady (Dimitriadis, Eq. 2) and unsteady (Edwards/Wagner, Eq. 3)."""

from aeroharvest.model.aerodynamics.quasi_steady import QuasiSteadyAerodynamics
from aeroharvest.model.aerodynamics.unsteady import UnsteadyAerodynamics, WagnerApproximation

Aerodynamics = QuasiSteadyAerodynamics | UnsteadyAerodynamics

__all__ = ["Aerodynamics", "QuasiSteadyAerodynamics", "UnsteadyAerodynamics", "WagnerApproximation"]
