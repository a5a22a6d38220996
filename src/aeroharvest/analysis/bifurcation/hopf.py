"""Hopf points and their type: the first Lyapunov coefficient and the amplitude law near the point.

At a Hopf point ``U_H`` the critical eigenvalues of ``A = df/dy(0)`` are ``+-i omega``. With the
critical eigenvectors ``A q = i omega q``, ``A^T p = -i omega p``, ``<p, q> = conj(p) . q = 1``, and
the second and third derivatives of the vector field at the equilibrium,
``B(u, v) = D^2 f(0)[u, v]`` and ``C(u, v, w) = D^3 f(0)[u, v, w]`` (from
:meth:`aeroharvest.integrators.VectorField.derivative`), the first Lyapunov coefficient is
(Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., Eq. (3.20))::

    l1 = Re[ <p, C(q, q, conj q)> - 2 <p, B(q, A^-1 B(q, conj q))>
             + <p, B(conj q, (2 i omega I - A)^-1 B(q, q))> ] / (2 omega)

with ``q`` scaled so that its ``h`` component is 1 (so ``l1`` does not depend on how the lag
states or the voltage are scaled). ``l1 < 0``: supercritical (stable cycles born above the Hopf
speed, a gentle LCO); ``l1 > 0``: subcritical (unstable cycles below it, a jump and hysteresis).
With ``sigma = dRe(lambda)/dp`` (``= Re <p, A_p q>``), the normal form
``z' = (sigma mu + i omega) z + omega l1 z |z|^2`` and ``h = 2 Re(z q_h)`` give the half
peak-to-peak amplitude of ``h`` near the point::

    A_h^2 = K_h (p - p_H) + O((p - p_H)^2),      K_h = -4 sigma / (omega l1)

A non-smooth case (freeplay) has no Lyapunov coefficient: the result says so.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TypedDict

import numpy as np
import numpy.typing as npt
from scipy.optimize import brentq

from aeroharvest import display
from aeroharvest.analysis.bifurcation.families import ParameterAxis
from aeroharvest.analysis.bifurcation.lyapunov import second_lyapunov_coefficient
from aeroharvest.analysis.linear.common import FlutterSettings, LinearFlutter, flutter_point
from aeroharvest.analysis.linear.dispatch import linear_flutter
from aeroharvest.analysis.linear.eigenvalues import eigenvalues_of_stack, oscillatory_growth
from aeroharvest.integrators import VectorField
from aeroharvest.model import AeroelasticSystem, Case
from aeroharvest.model.case import check_case
from aeroharvest.model.keys import with_values
from aeroharvest.results import Outcome, scalar_dataset
from aeroharvest.status import FlutterStatus, HopfStatus
from aeroharvest.validation import ParameterError, check_range

CRITICALITIES = ("supercritical", "subcritical", "degenerate", "not-smooth")
#: |l1| below this part of the size of its three contributions counts as zero.
DEGENERATE = 1e-9

#: A complex vector (the critical eigenvectors).
ComplexVector = npt.NDArray[np.complexfloating]


def _inverse_iteration(matrix: np.ndarray, shift: complex, steps: int = 3) -> ComplexVector:
    """The eigenvector of ``matrix`` for the eigenvalue nearest ``shift`` (known accurately)."""
    n = matrix.shape[0]
    shifted = matrix - shift * np.eye(n)
    # a start with every component: the null vector is then the growing one
    vector: ComplexVector = np.linspace(1.0, 2.0, n) + 0.5j * np.cos(np.arange(n))
    for _ in range(steps):
        try:
            vector = np.linalg.solve(shifted, vector)
        except np.linalg.LinAlgError:  # exactly singular: perturb the shift
            vector = np.linalg.solve(shifted - 1e-14 * abs(shift) * np.eye(n), vector)
        vector = vector / np.linalg.norm(vector)
    return vector


def critical_eigenvectors(
    matrix: np.ndarray, frequency: float, normalise: int = 0
) -> tuple[ComplexVector, ComplexVector]:
    """``q`` with ``A q = i omega q`` and component ``normalise`` equal to 1, and ``p`` with
    ``A^T p = -i omega p`` and ``conj(p) . q = 1``."""
    q = _inverse_iteration(matrix, 1j * frequency)
    if abs(q[normalise]) < 1e-12 * np.linalg.norm(q):
        raise ParameterError(
            f"the critical eigenvector has no component {normalise}: it cannot be normalised there"
        )
    q = q / q[normalise]
    p = _inverse_iteration(matrix.T, -1j * frequency)
    p = p / np.conj(np.vdot(p, q))  # vdot conjugates its first argument: <p, q> = 1
    return q, p


def first_lyapunov_coefficient(
    field: VectorField, frequency: float, q: ComplexVector, p: ComplexVector
) -> tuple[float, float]:
    """Kuznetsov's ``l1`` at the equilibrium ``0`` of ``field`` (module docstring), and the size
    of its three contributions (to judge a zero)."""
    a = field.matrix
    zero = np.zeros(field.size)
    n = field.size
    qb = np.conj(q)
    parts = [
        np.vdot(p, field.derivative(zero, q, q, qb)),
        -2.0
        * np.vdot(p, field.derivative(zero, q, np.linalg.solve(a, field.derivative(zero, q, qb)))),
        np.vdot(
            p,
            field.derivative(
                zero,
                qb,
                np.linalg.solve(2j * frequency * np.eye(n) - a, field.derivative(zero, q, q)),
            ),
        ),
    ]
    value = float(np.real(sum(parts))) / (2.0 * frequency)
    size = float(sum(abs(np.real(part)) for part in parts)) / (2.0 * frequency)
    return value, size


def bautin_coefficient(point: HopfPoint) -> tuple[float | None, float]:
    """``l2`` at a Hopf point found on a smooth section (:func:`second_lyapunov_coefficient`),
    and the size of its contributions; ``(None, 0)`` where it is not defined."""
    if point.status != HopfStatus.FOUND or point.q is None or point.p is None:
        return None, 0.0
    assert point.value is not None and point.frequency is not None and point.speed is not None
    case = point.case
    if point.parameter != "speed":  # "key (at speed S)": the case at the point's value
        key = point.parameter.split(" (at speed")[0]
        case = with_values(case, {key: point.value})
    field_ = AeroelasticSystem(case).vector_field(point.speed)
    if not field_.smooth:
        return None, 0.0
    return second_lyapunov_coefficient(field_, point.frequency, point.q, point.p)


@dataclass(frozen=True, kw_only=True, eq=False)
class HopfPoint(Outcome):
    """A Hopf point of a case in one parameter, with its type (see the module docstring).

    ``value`` is the parameter at the point (the Hopf speed for the speed), ``frequency`` is
    ``omega`` (over ``omega_h``), ``crossing_rate`` is ``sigma = dRe(lambda)/dp``,
    ``first_lyapunov_coefficient`` is ``l1`` (None where not defined), ``criticality`` one of
    ``"supercritical"``, ``"subcritical"``, ``"degenerate"``, ``"not-smooth"``, and
    ``amplitude_coefficient`` is ``K_h`` of ``A_h^2 = K_h (p - p_H)``. ``q`` and ``p`` are the
    critical eigenvectors (``q_h = 1``, ``<p, q> = 1``).

    Parameters
    ----------
    case : Case
        The case.
    parameter : str
        ``"speed"`` or the case key varied.
    speed : float or None
        The speed ``U/(omega_h b)`` (the Hopf speed, or the fixed speed for a case key).
    value : float or None
        The parameter at the Hopf point.
    frequency : float or None
        ``omega/omega_h`` at the point.
    crossing_rate : float or None
        ``sigma = d Re(lambda) / dp``.
    first_lyapunov_coefficient : float or None
        ``l1``: negative supercritical, positive subcritical.
    criticality : str or None
        ``"supercritical"``, ``"subcritical"``, ``"degenerate"`` or ``"not-smooth"``.
    amplitude_coefficient : float or None
        ``K_h`` of the predicted ``A_h^2 = K_h (p - p_H)``.
    status : HopfStatus
        ``"found"``, ``"not-found"`` or ``"unstable-at-start"``.
    message : str
        What was found, in words.
    q, p : numpy.ndarray or None, optional
        The critical right and left eigenvectors (``q_h = 1``, ``<p, q> = 1``).

    See Also
    --------
    hopf : Makes one.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> point = ah.hopf("seed-quasi-steady")
    >>> point.success, point.criticality
    (True, 'supercritical')
    >>> round(point.predicted_amplitude(2.1), 4)
    0.1091
    """

    case: Case
    parameter: str
    speed: float | None
    value: float | None
    frequency: float | None
    crossing_rate: float | None
    first_lyapunov_coefficient: float | None
    criticality: str | None
    amplitude_coefficient: float | None
    status: HopfStatus
    message: str
    q: np.ndarray | None = field(default=None, repr=False)
    p: np.ndarray | None = field(default=None, repr=False)

    __repr__ = display.text_repr
    _repr_html_ = display.html_repr

    def _summary(self) -> display.Summary:
        rows = [
            ("parameter", self.parameter, ""),
            ("value", self.value, display.SPEED if self.parameter == "speed" else ""),
            ("frequency", self.frequency, display.FREQUENCY),
            ("first_lyapunov_coefficient", self.first_lyapunov_coefficient, "l1"),
            ("criticality", self.criticality, ""),
            ("amplitude_coefficient", self.amplitude_coefficient, "K_h of A_h² = K_h (p − p_H)"),
        ]
        return display.Summary("HopfPoint", self.status, self.message, rows)

    def to_dict(self) -> dict:
        """Plain-data form (the CLI's JSON): ``value`` is the parameter's, ``speed`` the speed there.

        Returns
        -------
        dict
            The point, its coefficients, status, message, eigenvector and case.
        """

        def pair(vector):
            if vector is None:
                return None
            return [[float(z.real), float(z.imag)] for z in vector]

        return {
            "parameter": self.parameter,
            "value": self.value,
            "speed": self.speed,
            "frequency": self.frequency,
            "crossing_rate": self.crossing_rate,
            "first_lyapunov_coefficient": self.first_lyapunov_coefficient,
            "criticality": self.criticality,
            "amplitude_coefficient": self.amplitude_coefficient,
            "status": self.status,
            "message": self.message,
            "eigenvector": dict(zip(self.case.state_labels, pair(self.q) or [], strict=False)),
            "case": self.case.to_dict(),
        }

    def to_xarray(self):
        """The point's numbers as an ``xarray.Dataset`` of 0-d variables.

        Returns
        -------
        xarray.Dataset
            One 0-d variable per number of :meth:`to_dict`; status, message and case in the
            attributes.
        """
        return scalar_dataset(self.to_dict(), self.status, self.message, "hopf")

    def predicted_amplitude(self, value: float) -> float | None:
        """``A_h`` of the predicted cycle at parameter ``value`` (None on the side without).

        Parameters
        ----------
        value : float
            A value of the parameter.

        Returns
        -------
        float or None
            ``sqrt(K_h (value - p_H))`` in semichords, or None where no cycle is predicted.
        """
        if self.amplitude_coefficient is None or self.value is None:
            return None
        square = self.amplitude_coefficient * (value - self.value)
        return float(np.sqrt(square)) if square >= 0 else None


def _critical(matrix: np.ndarray) -> complex:
    _, critical = oscillatory_growth(eigenvalues_of_stack(matrix[None]))
    return complex(critical[0])


def _hopf_in_key(
    axis: ParameterAxis, low: float, high: float, points: int
) -> tuple[float, float] | None:
    """First crossing (either way) of the imaginary axis by an oscillatory mode in
    ``[low, high]`` of a case key: a scan, then Brent on the critical real part; the value and
    the frequency there (None: no crossing)."""
    grid = np.linspace(low, high, points)
    growth = np.array([_critical(axis.state_matrix(v)).real for v in grid])
    crossing = np.nonzero(np.sign(growth[:-1]) != np.sign(growth[1:]))[0]
    if crossing.size == 0:
        return None
    k = int(crossing[0])
    value = brentq(
        lambda v: _critical(axis.state_matrix(v)).real,
        grid[k],
        grid[k + 1],
        xtol=1e-14 * max(1.0, abs(grid[k])),
        rtol=1e-15,
        maxiter=200,
    )
    return float(value), abs(_critical(axis.state_matrix(value)).imag)


class _Where(TypedDict):
    """What a Hopf point is of: the case, the parameter and the speed."""

    case: Case
    parameter: str
    speed: float | None


class _Located(TypedDict):
    """Where a Hopf point is: the parameter's value, the frequency and the crossing rate."""

    value: float
    frequency: float
    crossing_rate: float


class _Unfound(TypedDict):
    """The numbers of a Hopf point that was not found: none."""

    value: None
    frequency: None
    crossing_rate: None
    first_lyapunov_coefficient: None
    criticality: None
    amplitude_coefficient: None


_UNFOUND: _Unfound = {
    "value": None,
    "frequency": None,
    "crossing_rate": None,
    "first_lyapunov_coefficient": None,
    "criticality": None,
    "amplitude_coefficient": None,
}


def hopf(
    case: Case,
    parameter: str = "speed",
    *,
    speed: float | None = None,
    range: tuple[float, float] | None = None,  # noqa: A002 - the name a user expects
    points: int = 201,
    settings: FlutterSettings | None = None,
) -> HopfPoint:
    """The first Hopf point of ``case`` in ``parameter`` and its type.

    Parameters
    ----------
    case : Case or str
        A :class:`Case`, a case file or a preset name.
    parameter : str, optional
        ``"speed"`` (the linear flutter point, found as :func:`linear_flutter` finds it), or a
        numeric case key (``"harvester.kappa"``...) at a fixed ``speed``, searched in ``range``
        on ``points`` values, then refined by Brent's method.
    speed : float, optional
        The speed, when the parameter is a case key.
    range : tuple of float, optional
        ``(low, high)`` of a case key.
    points : int, optional
        Values of a case key tried across ``range`` before the first crossing is refined.
    settings : FlutterSettings, optional
        The flutter search's settings (the speed range), for the speed.

    Returns
    -------
    HopfPoint
        The point, ``sigma``, ``l1``, the criticality and ``K_h``; ``status`` ``"found"``, or
        ``"not-found"`` / ``"unstable-at-start"`` with what to change.

    Raises
    ------
    ParameterError
        If ``parameter`` is not a numeric case key, ``speed`` or ``range`` is missing or wrong for a case key.

    See Also
    --------
    linear_flutter : The Hopf speed alone.
    continue_cycles : The branch of cycles from this point.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> point = ah.hopf("seed-quasi-steady")
    >>> point.criticality, round(point.value, 5), round(point.first_lyapunov_coefficient, 4)
    ('supercritical', 2.01674, -1.2192)
    """
    case = check_case(case)
    _check_time_domain(case)
    axis = ParameterAxis(case, parameter, speed)
    if axis.is_speed:
        if range is not None:
            low, high = range
            settings = FlutterSettings(min_speed=low, max_speed=high)
        return hopf_of_flutter(case, linear_flutter(case, settings))
    base: _Where = {"case": case, "parameter": axis.describe(), "speed": speed}
    if range is None:
        raise ParameterError(
            f"parameter {parameter!r} needs a range (low, high) to search", field="range"
        )
    low, high = (check_range(f"{parameter} range", v) for v in range)
    if not high > low:
        raise ParameterError(f"range = {range!r}: LOW < HIGH is needed")
    located = _hopf_in_key(axis, low, high, points)
    if located is None:
        message = (
            f"no oscillatory mode crosses the imaginary axis for {parameter} in "
            f"[{low:g}, {high:g}] at speed {speed:g}; widen the range"
        )
        return HopfPoint(**base, **_UNFOUND, status=HopfStatus.NOT_FOUND, message=message)
    value, frequency = located
    return _classified(axis, base, value, frequency)


def _check_time_domain(case: Case) -> None:
    if not case.aero.time_domain:
        raise ParameterError(
            f"aero.model = {case.aero.model_name!r} has no state matrix to normalise (it is "
            "frequency-domain only): use 'unsteady' or 'peters' for the Hopf analysis"
        )


def hopf_of_flutter(case: Case, flutter: LinearFlutter) -> HopfPoint:
    """The Hopf point in the speed at a flutter speed already found, and its type.

    :func:`hopf` for the speed without searching for the flutter speed again.

    Parameters
    ----------
    case : Case
        The case, with a time-domain aerodynamic model.
    flutter : LinearFlutter
        What :func:`linear_flutter` found for ``case``.

    Returns
    -------
    HopfPoint
        As :func:`hopf` returns it.

    Raises
    ------
    ParameterError
        If the model is frequency-domain only, or ``flutter`` is another case's.
    """
    _check_time_domain(case)
    if flutter.case != case:
        raise ParameterError("flutter: the linear flutter result of another case")
    axis = ParameterAxis(case)
    base: _Where = {"case": case, "parameter": axis.describe(), "speed": None}
    point = flutter_point(flutter)
    if point is None:
        status = (
            HopfStatus.UNSTABLE_AT_START
            if flutter.status == FlutterStatus.UNSTABLE_AT_START
            else HopfStatus.NOT_FOUND
        )
        return HopfPoint(**base, **_UNFOUND, status=status, message=flutter.message)
    speed, frequency = point
    return _classified(axis, base, speed, frequency)


def _classified(axis: ParameterAxis, base: _Where, value: float, frequency: float) -> HopfPoint:
    """The Hopf point at ``value`` (crossing at ``frequency``): ``sigma``, ``l1``, its type."""
    matrix = axis.state_matrix(value)
    system = axis.system(value)
    q, p = critical_eigenvectors(matrix, frequency, normalise=system.index("h"))
    sigma = float(np.real(np.vdot(p, axis.matrix_derivative(value) @ q)))
    field_ = axis.field(value)
    found: _Located = {"value": float(value), "frequency": float(frequency), "crossing_rate": sigma}
    if axis.is_speed:  # the speed at the Hopf point is the point's value
        base = {**base, "speed": float(value)}
    if not field_.smooth:
        return HopfPoint(
            **base,
            **found,
            first_lyapunov_coefficient=None,
            criticality="not-smooth",
            amplitude_coefficient=None,
            status=HopfStatus.FOUND,
            message=(
                "Hopf point of the linear system found; the first Lyapunov coefficient is not "
                "defined: the vector field is not smooth at the equilibrium (freeplay). Cycles "
                "exist below this point: continue them from a cycle found by lco"
            ),
            q=q,
            p=p,
        )
    l1, size = first_lyapunov_coefficient(field_, frequency, q, p)
    if size == 0.0 or abs(l1) <= DEGENERATE * size:
        criticality, coefficient = "degenerate", None
        # linear only where every nonlinear term vanishes; a quintic alone leaves l1 = 0 with
        # no contribution at all, and that is a Bautin point
        why = (
            "the section is linear: no cycles branch off"
            if not field_.terms
            else "l1 vanishes: a generalised Hopf (Bautin) point"
        )
        message = f"Hopf point found; degenerate ({why})"
    else:
        criticality = "supercritical" if l1 < 0 else "subcritical"
        coefficient = -4.0 * sigma / (frequency * l1)
        side = "above" if coefficient > 0 else "below"
        stable = "stable" if l1 < 0 else "unstable"
        message = (
            f"Hopf point found; {criticality} (l1 = {l1:.6g}): {stable} cycles branch off "
            f"{side} it, A_h^2 = {coefficient:.6g} (p - p_H)"
        )
    return HopfPoint(
        **base,
        **found,
        first_lyapunov_coefficient=l1,
        criticality=criticality,
        amplitude_coefficient=coefficient,
        status=HopfStatus.FOUND,
        message=message,
        q=q,
        p=p,
    )
