"""Linear stability: eigenvalues of ``A(U)`` against speed, the flutter (Hopf) and divergence speeds.

Accuracy across the harvester's whole range. With a small load resistance the electrical mode
``-1/(eta lambda)`` is huge (``-2.7e14`` at ``lambda = 1e-6``) and plain ``eig(A)`` loses the section's
modes to rounding (their real parts come out wrong by ``eps ||A||``, about 0.04 there). Two things keep
every digit:

* eigenvalues are computed by shift-and-invert, as ``sigma + 1/eig((A - sigma I)^-1)`` with
  ``sigma = 1``: the fast mode maps next to 0 and the section's modes keep full accuracy;
* the flutter point is refined on the reduced characteristic function ``det Z(i omega, U) = 0``
  (:meth:`AeroelasticSystem.characteristic`), where the circuit and the aerodynamic lag enter as
  rational functions of ``s`` that are well scaled for every ``lambda``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq, linear_sum_assignment

from aeroharvest.model import AeroelasticSystem, Case
from aeroharvest.validation import ParameterError, check_range

SHIFT = 1.0
OSCILLATORY = 1e-9  # |Im s| above which a mode counts as oscillatory (dimensionless frequency)


def _eigenvalues_of_stack(matrices: np.ndarray) -> np.ndarray:
    n = matrices.shape[-1]
    shifted = matrices - SHIFT * np.eye(n)
    try:
        inverse = np.linalg.inv(shifted)
    except np.linalg.LinAlgError:
        return np.linalg.eigvals(matrices)
    mapped = np.linalg.eigvals(inverse)
    with np.errstate(divide="ignore"):
        return SHIFT + 1.0 / mapped


def eigenvalues(case: Case, speed: float) -> np.ndarray:
    """Eigenvalues of ``A(U)`` at one dimensionless speed, sorted by frequency then growth rate."""
    values = _eigenvalues_of_stack(AeroelasticSystem(case).state_matrix(speed)[None])[0]
    return values[np.lexsort((values.real, values.imag))]


@dataclass(frozen=True, eq=False)
class EigenvalueSweep:
    """Eigenvalues of ``A(U)`` over speeds, tracked mode by mode (for root loci and V-g-f plots).

    ``eigenvalues[k, j]`` is mode ``j`` at ``speeds[k]``; modes are ordered at the first speed by
    frequency and followed by continuity. ``frequency = Im s`` and ``damping_ratio = -Re s / |s|``.
    """

    case: Case
    speeds: np.ndarray
    eigenvalues: np.ndarray

    @property
    def frequency(self) -> np.ndarray:
        """``Im s`` (frequency over ``omega_h``)."""
        return self.eigenvalues.imag

    @property
    def growth_rate(self) -> np.ndarray:
        """``Re s`` (over ``omega_h``); positive means unstable."""
        return self.eigenvalues.real

    @property
    def damping_ratio(self) -> np.ndarray:
        """``-Re s / |s|`` (``g/2`` of the V-g method for a lightly damped mode)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return -self.eigenvalues.real / np.abs(self.eigenvalues)

    def to_xarray(self):
        """As an ``xarray.Dataset`` with dimensions ``speed`` and ``mode``."""
        import xarray as xr

        return xr.Dataset(
            {
                "growth_rate": (("speed", "mode"), self.growth_rate),
                "frequency": (("speed", "mode"), self.frequency),
                "damping_ratio": (("speed", "mode"), self.damping_ratio),
            },
            coords={"speed": self.speeds, "mode": np.arange(self.eigenvalues.shape[1])},
            attrs={"analysis": "eigenvalues", "case": repr(self.case.to_dict())},
        )


def eigenvalue_sweep(case: Case, speeds: np.ndarray) -> EigenvalueSweep:
    """Eigenvalues of ``A(U)`` at every speed in ``speeds``, tracked by continuity."""
    speeds = np.asarray(speeds, dtype=float)
    if speeds.ndim != 1 or speeds.size == 0:
        raise ParameterError("speeds must be a non-empty 1-D array")
    raw = _eigenvalues_of_stack(AeroelasticSystem(case).state_matrices(speeds))
    tracked = np.empty_like(raw)
    first = raw[0]
    tracked[0] = first[np.lexsort((first.real, first.imag))]
    for k in range(1, len(speeds)):
        cost = np.abs(tracked[k - 1][:, None] - raw[k][None, :])
        rows, cols = linear_sum_assignment(cost)
        tracked[k, rows] = raw[k, cols]
    return EigenvalueSweep(case=case, speeds=speeds, eigenvalues=tracked)


def _oscillatory_growth(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Largest real part among oscillatory modes, and the eigenvalue that has it, per row."""
    mask = np.abs(values.imag) > OSCILLATORY
    real = np.where(mask, values.real, -np.inf)
    index = np.argmax(real, axis=-1)
    critical = np.take_along_axis(values, index[..., None], axis=-1)[..., 0]
    return np.take_along_axis(real, index[..., None], axis=-1)[..., 0], critical


def polish_eigenvalue(
    system: AeroelasticSystem, s: complex, speed: float, iterations: int = 30
) -> complex:
    """Newton's method on ``det Z(s) = 0`` from ``s``; returns ``s`` unchanged if it wanders off."""
    start = complex(s)
    current = start
    for _ in range(iterations):
        value, slope = system.characteristic(current, speed)
        if slope == 0:
            break
        step = value / slope
        current -= step
        if abs(step) <= 4e-16 * abs(current):
            break
    if not np.isfinite(current) or abs(current - start) > 1e-2 * max(1.0, abs(start)):
        return start
    return current


@dataclass(frozen=True, kw_only=True)
class FlutterSettings:
    """Settings of the linear flutter search.

    ``min_speed`` to ``max_speed`` is scanned on a grid (uniform up to 1, then geometric with ratio
    ``1 + step``); the first crossing of an oscillatory mode is refined to ``rtol``.
    """

    min_speed: float = 1e-3
    max_speed: float = 200.0
    step: float = 0.01
    rtol: float = 1e-13

    def __post_init__(self) -> None:
        check_range("flutter.min_speed", self.min_speed, above=0.0)
        check_range("flutter.max_speed", self.max_speed, above=self.min_speed)
        check_range("flutter.step", self.step, above=0.0, at_most=0.5)
        check_range("flutter.rtol", self.rtol, above=0.0, below=1e-3)

    def grid(self) -> np.ndarray:
        """The speeds scanned."""
        low = np.arange(self.min_speed, min(1.0, self.max_speed), self.step)
        start = max(1.0, self.min_speed)
        count = int(np.ceil(np.log(self.max_speed / start) / np.log1p(self.step))) + 1
        high = start * (1.0 + self.step) ** np.arange(max(count, 1))
        grid = np.unique(np.concatenate([low, high[high < self.max_speed], [self.max_speed]]))
        return grid


@dataclass(frozen=True, kw_only=True, eq=False)
class LinearFlutter:
    """Linear flutter (Hopf) and divergence speeds of a case.

    ``speed`` is ``U/(omega_h b)`` where the largest real part of an oscillatory mode of ``A(U)``
    first crosses zero (None if it does not in the scanned range), ``frequency`` is ``omega/omega_h``
    there, ``divergence_speed`` the first speed where a real eigenvalue crosses zero.
    ``critical_real_part`` is ``Re s`` of the critical eigenvalue of ``A`` at ``speed``, recomputed
    from the state matrix as a check.
    """

    case: Case
    speed: float | None
    frequency: float | None
    divergence_speed: float | None
    status: str
    message: str
    critical_real_part: float | None
    settings: FlutterSettings = field(default_factory=FlutterSettings)

    def to_dict(self) -> dict:
        """Plain-data form (the CLI's JSON)."""
        return {
            "flutter_speed": self.speed,
            "flutter_frequency": self.frequency,
            "divergence_speed": self.divergence_speed,
            "status": self.status,
            "message": self.message,
            "critical_real_part": self.critical_real_part,
            "settings": {
                "min_speed": self.settings.min_speed,
                "max_speed": self.settings.max_speed,
                "step": self.settings.step,
                "rtol": self.settings.rtol,
            },
            "case": self.case.to_dict(),
        }


def _refine_hopf(
    system: AeroelasticSystem,
    low: float,
    high: float,
    guess_speed: float,
    guess_frequency: float,
    rtol: float,
) -> tuple[float, float]:
    """Solve ``det Z(i omega, U) = 0`` for ``(U, omega)`` by Newton, falling back to bisection."""
    speed, omega = guess_speed, guess_frequency
    for _ in range(40):
        value, slope = system.characteristic(1j * omega, speed)
        du = 1e-6 * max(1.0, speed)
        plus, _ = system.characteristic(1j * omega, speed + du)
        minus, _ = system.characteristic(1j * omega, speed - du)
        d_speed = (plus - minus) / (2 * du)
        d_omega = 1j * slope
        jac = np.array([[d_speed.real, d_omega.real], [d_speed.imag, d_omega.imag]])
        try:
            delta = np.linalg.solve(jac, -np.array([value.real, value.imag]))
        except np.linalg.LinAlgError:
            break
        speed += delta[0]
        omega += delta[1]
        if abs(delta[0]) <= rtol * abs(speed) and abs(delta[1]) <= rtol * abs(omega):
            break
    width = high - low
    if np.isfinite(speed) and low - 0.5 * width <= speed <= high + 0.5 * width:
        return float(speed), float(abs(omega))

    def growth(u: float) -> float:
        values = _eigenvalues_of_stack(system.state_matrix(u)[None])[0]
        _, crit = _oscillatory_growth(values[None])
        return polish_eigenvalue(system, complex(crit[0]), u).real

    speed = brentq(growth, low, high, xtol=1e-300, rtol=max(rtol, 1e-15), maxiter=200)
    values = _eigenvalues_of_stack(system.state_matrix(speed)[None])[0]
    _, crit = _oscillatory_growth(values[None])
    return float(speed), float(abs(polish_eigenvalue(system, complex(crit[0]), speed).imag))


def divergence_speed(case: Case, settings: FlutterSettings | None = None) -> float | None:
    """First speed where ``det Z(0, U)`` (the static stiffness) changes sign, or None."""
    settings = settings or FlutterSettings()
    system = AeroelasticSystem(case)

    def static(u: float) -> float:
        return system.characteristic(0.0, u)[0].real

    grid = settings.grid()
    values = np.array([static(u) for u in grid])
    change = np.nonzero(np.sign(values[:-1]) * np.sign(values[1:]) <= 0)[0]
    if change.size == 0:
        return None
    k = change[0]
    if values[k] == 0.0:
        return float(grid[k])
    return float(brentq(static, grid[k], grid[k + 1], xtol=1e-300, rtol=1e-15, maxiter=200))


def linear_flutter(case: Case, settings: FlutterSettings | None = None) -> LinearFlutter:
    """Linear flutter speed and frequency of ``case`` (eigenvalues of ``A(U)``, refined on ``det Z``).

    The nonlinear term ``delta h^3`` has no part in it: it leaves the linearisation, and so the Hopf
    point, unchanged.
    """
    settings = settings or FlutterSettings()
    system = AeroelasticSystem(case)
    grid = settings.grid()
    values = _eigenvalues_of_stack(system.state_matrices(grid))
    growth, critical = _oscillatory_growth(values)
    divergence = divergence_speed(case, settings)
    if growth[0] >= 0.0:
        return LinearFlutter(
            case=case,
            speed=None,
            frequency=None,
            divergence_speed=divergence,
            status="unstable-at-start",
            critical_real_part=None,
            settings=settings,
            message=f"an oscillatory mode is already unstable at the lowest speed "
            f"{grid[0]:g}; lower flutter.min_speed",
        )
    crossings = np.nonzero((growth[:-1] < 0.0) & (growth[1:] >= 0.0))[0]
    if crossings.size == 0:
        return LinearFlutter(
            case=case,
            speed=None,
            frequency=None,
            divergence_speed=divergence,
            status="stable",
            critical_real_part=None,
            settings=settings,
            message=f"no oscillatory mode crosses to instability up to speed "
            f"{grid[-1]:g}; raise flutter.max_speed to look further",
        )
    k = crossings[0]
    fraction = -growth[k] / (growth[k + 1] - growth[k])
    guess = grid[k] + fraction * (grid[k + 1] - grid[k])
    omega0 = abs(critical[k].imag) + fraction * (abs(critical[k + 1].imag) - abs(critical[k].imag))
    speed, frequency = _refine_hopf(system, grid[k], grid[k + 1], guess, omega0, settings.rtol)
    check_values = _eigenvalues_of_stack(system.state_matrix(speed)[None])[0]
    nearest = check_values[np.argmin(np.abs(check_values - 1j * frequency))]
    message = "flutter (Hopf point) found"
    if divergence is not None and divergence < speed:
        message += f"; note that static divergence comes first, at {divergence:.10g}"
    return LinearFlutter(
        case=case,
        speed=speed,
        frequency=frequency,
        divergence_speed=divergence,
        status="flutter",
        critical_real_part=float(nearest.real),
        settings=settings,
        message=message,
    )
