"""A harmonic plunge force or base acceleration: a shaker test, at any speed.

``[forcing]`` drives the section at ``Omega / omega_h`` (``frequency``) with

* ``plunge_force`` ``f cos(Omega tau)`` on the right of Eq. (1)'s plunge row (dimensionless:
  ``F / (m omega_h^2 b)``), or
* ``base_acceleration`` ``a cos(Omega tau)`` of the mount, positive down as ``h`` (dimensionless:
  ``a / (omega_h^2 b)``):
  ``h`` is then the plunge *relative to the mount*, as the springs, dampers, freeplay and the
  transducer see it, while the inertia and the air see the absolute motion ``h + h_b`` with
  ``h_b = -a cos(Omega tau) / Omega^2``. The plunging mass and the apparent mass take
  ``-M e_h h_b''``, the air's damping and stiffness ``-C e_h h_b'`` and ``-K e_h h_b``, and its lag
  states are driven by ``h_b`` and ``h_b'`` as by the airfoil's own plunge (the loads are linear).

Both may be given (they add). The time-domain commands integrate the forced section as an
autonomous system: two states ``forcing_cos, forcing_sin`` (:data:`FORCING_LABELS`) carry the phase,
``c' = -Omega s``, ``s' = Omega c`` from ``(1, 0)``, and the forcing is a pair of columns ``B`` of
the linear part (:func:`forcing_columns`)::

    y' = A(U) y + sum_t g_t phi_t(y[k_t]) + B [c, s]^T.

So the compiled kernels need nothing new. The stability analyses (flutter, eigenvalues, Hopf,
boundaries) describe the unforced section; :func:`~aeroharvest.frequency_response` is the exact
linear response to either input.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aeroharvest.model.loads import LinearLoads
from aeroharvest.validation import ParameterError, check_range, check_real

#: The states that carry the forcing's phase, after the section's own.
FORCING_LABELS = ("forcing_cos", "forcing_sin")
#: Where the phase states start: ``cos(0), sin(0)``.
FORCING_START = (1.0, 0.0)


@dataclass(frozen=True, kw_only=True)
class Forcing:
    """A harmonic plunge force and/or base acceleration (see the module docstring).

    Parameters
    ----------
    frequency : float
        ``Omega / omega_h``, > 0 (radians per unit of ``tau = omega_h t``).
    plunge_force : float, optional
        Amplitude of the plunge force ``F / (m omega_h^2 b)``.
    base_acceleration : float, optional
        Amplitude of the mount's acceleration ``a / (omega_h^2 b)``.

    Raises
    ------
    ParameterError
        For a frequency that is not positive, or an amplitude that is not a finite number.

    Examples
    --------
    >>> from aeroharvest.model.forcing import Forcing
    >>> Forcing(frequency=0.8, plunge_force=1e-3).period
    7.853981633974483
    """

    frequency: float
    plunge_force: float = 0.0
    base_acceleration: float = 0.0

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(
            self,
            "frequency",
            check_range("forcing.frequency", self.frequency, above=0.0, meaning="Omega/omega_h"),
        )
        for name in ("plunge_force", "base_acceleration"):
            set_(self, name, check_real(f"forcing.{name}", getattr(self, name)))

    @property
    def period(self) -> float:
        """The forcing's period ``2 pi / frequency``, in ``tau``."""
        return 2.0 * np.pi / self.frequency

    def phase_block(self) -> np.ndarray:
        """The 2x2 linear part of the phase states: ``c' = -Omega s``, ``s' = Omega c``."""
        w = self.frequency
        return np.array([[0.0, -w], [w, 0.0]])


def forcing_columns(
    forcing: Forcing,
    *,
    total_mass: np.ndarray,
    structure_mass: np.ndarray,
    aero: LinearLoads,
    size: int,
) -> np.ndarray:
    """The columns ``B`` (shape ``(size, 2)``, on ``c`` and ``s``) of the forcing.

    Parameters
    ----------
    forcing : Forcing
        The forcing.
    total_mass : numpy.ndarray
        The section's 2x2 mass matrix with every part's (what the rate rows are solved with).
    structure_mass : numpy.ndarray
        The structure's own 2x2 mass matrix (the inertia the base's acceleration acts on).
    aero : LinearLoads
        The aerodynamic loads at the speed; their lag states follow the four mechanical states.
    size : int
        The number of the section's states.

    Returns
    -------
    numpy.ndarray
        ``(size, 2)``.
    """
    w, a = forcing.frequency, forcing.base_acceleration
    force = np.zeros((2, 2))  # generalised force on (h, alpha), on (c, s)
    force[0, 0] = forcing.plunge_force
    columns = np.zeros((size, 2))
    if a != 0.0:
        # h_b = -a/w^2 c, h_b' = a/w s, h_b'' = a c: the inertia and the air see h + h_b
        inertia = (structure_mass + aero.mass)[:, 0]
        force[:, 0] += -inertia * a + aero.stiffness[:, 0] * a / w**2
        force[:, 1] += -aero.damping[:, 0] * a / w
        lag = slice(4, 4 + aero.internal_state_count)
        columns[lag, 0] = -aero.input_displacement[:, 0] * a / w**2
        columns[lag, 1] = aero.input_velocity[:, 0] * a / w
    columns[2:4] = np.linalg.solve(total_mass, force)
    return columns


def drive(matrix: np.ndarray, columns: np.ndarray, forcing: Forcing) -> np.ndarray:
    """The forced system's linear part: ``[[A, B], [0, W]]`` with the phase block ``W``.

    Parameters
    ----------
    matrix : numpy.ndarray
        ``A`` of the section, ``(n, n)``.
    columns : numpy.ndarray
        ``B``, ``(n, 2)`` (:func:`forcing_columns`).
    forcing : Forcing
        The forcing.

    Returns
    -------
    numpy.ndarray
        ``(n + 2, n + 2)``.
    """
    n = matrix.shape[-1]
    out = np.zeros((n + 2, n + 2))
    out[:n, :n] = matrix
    out[:n, n:] = columns
    out[n:, n:] = forcing.phase_block()
    return out


def check_unforced(case, analysis: str) -> None:
    """Refuse a forced case where ``analysis`` looks for the free section's own motions.

    Parameters
    ----------
    case : Case
        The case.
    analysis : str
        What refuses it, in words (``"the search for the nonlinear flutter speed"``).

    Raises
    ------
    ParameterError
        If ``case`` has a ``forcing``.
    """
    if case.forcing is not None:
        raise ParameterError(
            f"case {case.name!r} has a [forcing]: {analysis} is of the free section, whose own "
            "motions a forcing hides; simulate, march and sweep integrate the forcing and "
            "frequency_response gives the linear response to it. Remove [forcing] for this one.",
            field="forcing",
        )
