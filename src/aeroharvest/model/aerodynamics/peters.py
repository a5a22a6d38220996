"""Peters' finite-state inflow: thin-airfoil loads with ``N`` induced-flow states.

Peters, Karunamoorthy & Cao (1995), "Finite state induced flow models. Part I: two-dimensional
thin airfoil", J. Aircraft 32(2), as written in Hodges & Pierce, *Introduction to Structural
Dynamics and Aeroelasticity* (Ch. 5; the formulas below also checked against the documentation of
Aeroelasticity.jl, byuflowlab): the loads are Theodorsen's thin-airfoil terms
(:mod:`.thin_airfoil`) with the circulatory downwash ``Q_c = Q - lambda_0``, the induced flow
``lambda_0 = (1/2) b^T lambda`` given by ``N`` states that obey (dimensional form, ``t``)::

    A lambda_dot + (U/b) lambda = c (h_ddot + U alpha_dot + b (1/2 - a) alpha_ddot)

    A = D + d b^T + c d^T + (1/2) c b^T
    D_nm = 1/(2n) (n = m + 1),  -1/(2n) (n = m - 1),  0 otherwise
    b_n = (-1)^(n-1) (N + n - 1)! / ((N - n - 1)! (n!)^2)   (n < N),   b_N = (-1)^(N+1)
    c_n = 2/n,   d_n = 1/2 (n = 1), 0 otherwise

In this package's scaling (``lambda`` over ``omega_h b``, ``' = d/dtau``, ``U = U/(omega_h b)``)
the right-hand side is ``c Q'`` with ``Q = h' + U alpha + (1/2 - a) alpha'``, since
``Q' = h'' + U alpha' + (1/2 - a) alpha''``::

    A lambda' + U lambda = c Q'.

Its lift deficiency is ``C_N(k) = 1 - (1/2) i k b^T (i k A + I)^(-1) c``
(:meth:`PetersAerodynamics.lift_deficiency`), which tends to Theodorsen's ``C(k)`` as ``N`` grows,
not monotonically.

States. The right-hand side holds accelerations, which the parts' interface
(:class:`~aeroharvest.model.loads.LinearLoads`: ``z' = E_d q + E_v q' + F z``) does not take, so
the inflow is carried as its lag ``zeta = lambda - g Q`` with ``g = A^(-1) c`` (the inflow less its
impulsive response to the downwash). Then ``A zeta' = -U lambda``, i.e.::

    zeta' = -U A^(-1) (zeta + g Q),      lambda_0 = (1/2) b^T zeta + gamma_0 Q,
    gamma_0 = (1/2) b^T A^(-1) c,

and ``zeta = 0`` is the indicial (Wagner) start: a step in ``Q`` gives ``lambda(0+) = g Q``,
``Q_c(0+) = (1 - gamma_0) Q`` with ``1 - gamma_0`` near Wagner's ``phi(0) = 1/2``.

The states ``lag_1 .. lag_N`` are the modal coordinates ``xi`` of ``zeta = T xi`` (``T``: the real
eigenvector basis of ``A``, each block scaled so that input and output weigh alike). In the
original coordinates the realisation is badly scaled (``b_n`` reaches 4e5 at ``N = 10``, with
alternating signs, and ``s I + U A^(-1)`` has a condition number near 1e7): the eliminated
impedance lost six digits there. ``T`` is computed in floating point, but the transformation
itself (``T^(-1) A^(-1) T``, ``T^(-1) A^(-1) g``, ``b^T T``) is done in exact rational arithmetic,
so the realisation has exactly the transfer function of the published coefficients up to the
final rounding. Recover ``lambda = T xi + g Q`` with :meth:`PetersAerodynamics.inflow`.

Why ``N <= 10``: with the 1995 coefficients the largest error of ``C_N(k)`` against ``C(k)`` falls
(unevenly) up to ``N = 10`` and grows again from ``N = 11``-``12`` (``b_n`` grows like
``(2N)!/(N!)^2`` and ``A``'s condition number passes 1e9 at ``N = 12``); at ``N = 16`` ``A`` has an
eigenvalue with negative real part and the inflow states themselves are unstable.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from fractions import Fraction
from math import factorial
from numbers import Real
from typing import ClassVar, SupportsInt

import numpy as np

from aeroharvest.model.aerodynamics.thin_airfoil import (
    ATTACHED_FLOW_PITCH,
    ThinAirfoilTerms,
    check_elastic_axis,
    check_mass_ratio,
    check_max_pitch,
)
from aeroharvest.model.loads import LinearLoads, impedance_doc
from aeroharvest.validation import ParameterError

MAX_STATES = 10
DEFAULT_STATES = 6


def check_states(value: object) -> int:
    """The number of inflow states: a whole number from 1 to :data:`MAX_STATES`.

    A whole float (``6.0``, as a sweep passes its values) is taken as that integer.
    """
    # every real number type of Python and NumPy converts with __int__ (Fraction since 3.11)
    if (
        isinstance(value, bool)
        or not isinstance(value, Real)
        or not isinstance(value, SupportsInt)
        or not np.isfinite(float(value))
    ):
        raise ParameterError(
            f"aero.states = {value!r} must be a whole number of inflow states from 1 to "
            f"{MAX_STATES}"
        )
    if float(value) != int(value):
        raise ParameterError(
            f"aero.states = {value!r} must be a whole number of inflow states from 1 to "
            f"{MAX_STATES}"
        )
    number = int(value)
    if not 1 <= number <= MAX_STATES:
        raise ParameterError(
            f"aero.states = {value!r} is out of range: allowed is 1 to {MAX_STATES} (with the "
            "1995 coefficients of Peters et al. the approximation of Theodorsen's C(k) degrades "
            "again from about N = 12, and A is too ill-conditioned to go further)"
        )
    return number


def _exact_inverse(matrix: list[list[Fraction]]) -> list[list[Fraction]]:
    """Gauss-Jordan inverse in rational arithmetic (``A`` is small and ill-conditioned)."""
    n = len(matrix)
    work = [row[:] + [Fraction(int(i == j)) for j in range(n)] for i, row in enumerate(matrix)]
    for col in range(n):
        pivot = next(r for r in range(col, n) if work[r][col] != 0)
        work[col], work[pivot] = work[pivot], work[col]
        scale = work[col][col]
        work[col] = [x / scale for x in work[col]]
        for r in range(n):
            if r != col and work[r][col] != 0:
                factor = work[r][col]
                work[r] = [x - factor * y for x, y in zip(work[r], work[col], strict=True)]
    return [row[n:] for row in work]


def _product(left: list[list[Fraction]], right: list[list[Fraction]]) -> list[list[Fraction]]:
    n, m, p = len(left), len(right), len(right[0])
    return [
        [sum((left[i][k] * right[k][j] for k in range(m)), Fraction(0)) for j in range(p)]
        for i in range(n)
    ]


def _modal_basis(inverse: np.ndarray, drive: np.ndarray, readout: np.ndarray) -> np.ndarray:
    """Real eigenvector basis of ``A^(-1)`` (a pair ``v, conj v`` as ``Re v, Im v``), each block
    scaled so that its input ``T^(-1) drive`` and output ``readout T`` have the same size."""
    values, vectors = np.linalg.eig(inverse)
    columns: list[np.ndarray] = []
    blocks: list[slice] = []
    taken = np.zeros(len(values), dtype=bool)
    for i in np.argsort(np.abs(values)):
        if taken[i]:
            continue
        taken[i] = True
        if abs(values[i].imag) <= 1e-12 * abs(values[i]):
            blocks.append(slice(len(columns), len(columns) + 1))
            columns.append(vectors[:, i].real)
            continue
        partner = np.argmin(np.where(taken, np.inf, np.abs(values - np.conj(values[i]))))
        taken[partner] = True
        v = vectors[:, i] if values[i].imag > 0 else vectors[:, partner]
        blocks.append(slice(len(columns), len(columns) + 2))
        columns.extend([v.real, v.imag])
    basis = np.column_stack(columns)
    coordinates = np.linalg.solve(basis, drive)
    weights = readout @ basis
    for block in blocks:
        size_in = np.linalg.norm(coordinates[block])
        size_out = np.linalg.norm(weights[block])
        if size_in > 0 and size_out > 0:
            basis[:, block] *= np.sqrt(size_in / size_out)
    return basis


@dataclass(frozen=True, eq=False)
class PetersCoefficients:
    """The matrices of Peters et al. (1995) for ``N`` states (module docstring), read-only.

    ``A``, ``b``, ``c``, ``d`` as published; ``A_inverse``, ``g = A^(-1) c`` and
    ``gamma_0 = (1/2) b^T A^(-1) c`` derived exactly. The realisation of the lag in modal
    coordinates (module docstring): ``xi' = U (rates xi + drive Q)``, ``zeta = basis xi`` and
    ``Q_c = Q - lambda_0 = (1 - gamma_0) Q + readout xi`` (``readout = -(1/2) b^T basis``).
    """

    states: int
    A: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    A_inverse: np.ndarray
    g: np.ndarray
    gamma_0: float
    basis: np.ndarray
    rates: np.ndarray
    drive: np.ndarray
    readout: np.ndarray


@functools.cache
def peters_coefficients(states: int) -> PetersCoefficients:
    """:class:`PetersCoefficients` for ``states`` inflow states (1 to :data:`MAX_STATES`)."""
    n_states = check_states(states)
    rng = range(1, n_states + 1)
    b = [
        Fraction((-1) ** (n - 1) * factorial(n_states + n - 1), factorial(n_states - n - 1))
        / factorial(n) ** 2
        if n < n_states
        else Fraction((-1) ** (n_states + 1))
        for n in rng
    ]
    c = [Fraction(2, n) for n in rng]
    d = [Fraction(1, 2) if n == 1 else Fraction(0) for n in rng]

    def big_d(n: int, m: int) -> Fraction:
        if n == m + 1:
            return Fraction(1, 2 * n)
        if n == m - 1:
            return Fraction(-1, 2 * n)
        return Fraction(0)

    a = [
        [
            big_d(n, m)
            + d[n - 1] * b[m - 1]
            + c[n - 1] * d[m - 1]
            + Fraction(1, 2) * c[n - 1] * b[m - 1]
            for m in rng
        ]
        for n in rng
    ]
    inverse = _exact_inverse(a)
    g = [sum(inverse[i][j] * c[j] for j in range(n_states)) for i in range(n_states)]
    gamma_0 = Fraction(1, 2) * sum(bi * gi for bi, gi in zip(b, g, strict=True))
    drive_original = [-sum(inverse[i][j] * g[j] for j in range(n_states)) for i in range(n_states)]
    readout_original = [-Fraction(1, 2) * bi for bi in b]
    basis = _modal_basis(
        np.array([[float(x) for x in row] for row in inverse]),
        np.array([float(x) for x in drive_original]),
        np.array([float(x) for x in readout_original]),
    )
    t = [[Fraction(float(x)) for x in row] for row in basis]
    t_inverse = _exact_inverse(t)
    rates = _product(t_inverse, _product([[-x for x in row] for row in inverse], t))
    drive = [
        sum(t_inverse[i][j] * drive_original[j] for j in range(n_states)) for i in range(n_states)
    ]
    readout = [sum(readout_original[i] * t[i][j] for i in range(n_states)) for j in range(n_states)]

    def array(values) -> np.ndarray:
        out = np.array(values, dtype=float)
        out.setflags(write=False)
        return out

    return PetersCoefficients(
        states=n_states,
        A=array([[float(x) for x in row] for row in a]),
        b=array([float(x) for x in b]),
        c=array([float(x) for x in c]),
        d=array([float(x) for x in d]),
        A_inverse=array([[float(x) for x in row] for row in inverse]),
        g=array([float(x) for x in g]),
        gamma_0=float(gamma_0),
        basis=array(basis),
        rates=array([[float(x) for x in row] for row in rates]),
        drive=array([float(x) for x in drive]),
        readout=array([float(x) for x in readout]),
    )


@dataclass(frozen=True, kw_only=True)
class PetersAerodynamics:
    """Peters' finite-state inflow loads with ``states`` induced-flow states, chord ``c = 2b``.

    Parameters
    ----------
    mu : float
        Mass ratio ``m / (pi rho b^2)``.
    a : float
        Elastic-axis position in semichords aft of mid-chord.
    states : int, optional
        Number ``N`` of inflow states, 1 to 10 (default 6; module docstring says why not more).
    max_pitch : float, optional
        The pitch amplitude up to which the model's attached-flow loads are taken as valid, rad
        (default 10 degrees); results beyond it carry a warning.

    Raises
    ------
    ParameterError
        For a non-positive ``mu``, ``a`` outside -1 to 1, or ``states`` not 1 to 10.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> ah.PetersAerodynamics(mu=40.0, a=-0.4, states=4).state_labels
    ('lag_1', 'lag_2', 'lag_3', 'lag_4')
    """

    mu: float
    a: float
    states: int = DEFAULT_STATES
    max_pitch: float = ATTACHED_FLOW_PITCH

    model_name = "peters"
    reading = "canonical (c = 2b)"
    time_domain: ClassVar[bool] = True

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "mu", check_mass_ratio(self.mu))
        set_(self, "a", check_elastic_axis(self.a))
        set_(self, "max_pitch", check_max_pitch(self.max_pitch))
        set_(self, "states", check_states(self.states))

    @property
    def state_labels(self) -> tuple[str, ...]:
        """``lag_1 .. lag_N``: modal coordinates of the inflow lag ``lambda - g Q`` (module docstring).

        Returns
        -------
        tuple of str
            ``lag_1`` to ``lag_N``.
        """
        return tuple(f"lag_{n}" for n in range(1, self.states + 1))

    @property
    def coefficients(self) -> PetersCoefficients:
        """The matrices ``A, b, c, d`` of Peters et al. (1995) for this ``N``.

        Returns
        -------
        PetersCoefficients
            The matrices for ``N = states``.
        """
        return peters_coefficients(self.states)

    def loads(self, speed: float) -> LinearLoads:
        """Linear loads and inflow dynamics at one speed.

        ``Q_c = (1 - gamma_0) Q - (1/2) b^T zeta`` and ``zeta' = -U A^(-1) (zeta + g Q)``, with
        ``zeta = T xi`` in the modal coordinates ``xi`` that are the states (module docstring).

        Parameters
        ----------
        speed : float
            ``U/(omega_h b)``.

        Returns
        -------
        LinearLoads
            With the ``N`` inflow states.
        """
        terms = ThinAirfoilTerms(self.mu, self.a, 2.0)
        p = self.coefficients
        weights = terms.circulatory_weights(speed)
        q_v = terms.downwash_velocity()
        q_d = terms.downwash_displacement(speed)
        direct = 1.0 - p.gamma_0
        return LinearLoads(
            mass=terms.mass(),
            damping=terms.noncirculatory_damping(speed) - direct * np.outer(weights, q_v),
            stiffness=-direct * np.outer(weights, q_d),
            output=np.outer(weights, p.readout),
            input_displacement=speed * np.outer(p.drive, q_d),
            input_velocity=speed * np.outer(p.drive, q_v),
            dynamics=speed * np.array(p.rates),
        )

    @impedance_doc(
        """Impedance ``Z(s)`` (``F = -Z q``) and ``dZ/ds``: the states eliminated from :meth:`loads`."""
    )
    def impedance(self, s: complex, speed: float) -> tuple[np.ndarray, np.ndarray]:

        return self.loads(speed).impedance(s)

    def lift_deficiency(self, p):
        """``C_N(p) = 1 - (1/2) p b^T (p A + I)^(-1) c`` at ``p = s b / U`` (``= i k``).

        The closed form of the inflow's effect, ``Q_c = C_N Q``; at ``p = i k`` it is the
        approximation of Theodorsen's ``C(k)``. Evaluated in the well-conditioned modal form
        ``1 - gamma_0 + readout (p I - rates)^(-1) drive`` (the same function, exactly).

        Parameters
        ----------
        p : complex or numpy.ndarray
            ``s b / U`` (``i k`` on the imaginary axis).

        Returns
        -------
        complex or numpy.ndarray
            ``C_N(p)``.
        """
        coefficients = self.coefficients
        p = np.asarray(p, dtype=complex)
        flat = p.reshape(-1)
        n = coefficients.states
        pencil = flat[:, None, None] * np.eye(n) - coefficients.rates
        drive = np.broadcast_to(coefficients.drive, (flat.size, n))[..., None]
        solved = np.linalg.solve(pencil, drive)[..., 0]
        value = 1.0 - coefficients.gamma_0 + solved @ coefficients.readout
        value = value.reshape(p.shape)
        return value[()] if value.ndim == 0 else value

    def inflow(self, lag: np.ndarray, downwash: np.ndarray) -> np.ndarray:
        """The inflow states ``lambda = T xi + g Q`` of Peters et al. from the carried states.

        ``lag`` holds the states ``xi`` last (``(..., N)``), ``downwash`` is ``Q`` (``(...)``).

        Parameters
        ----------
        lag : numpy.ndarray
            The states ``xi``, last axis ``N``.
        downwash : numpy.ndarray
            ``Q``.

        Returns
        -------
        numpy.ndarray
            ``lambda``, shape of ``lag``.
        """
        p = self.coefficients
        return np.asarray(lag) @ p.basis.T + np.multiply.outer(np.asarray(downwash), p.g)
