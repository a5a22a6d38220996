"""An independent implementation of the typical section of the seed paper, for the tests.

Written from ``../shared/docs/model.md`` and the seed paper alone, in plain NumPy/SciPy: nothing
here imports aeroharvest or was taken from its source. A section is given as a plain dictionary
(the layout of ``Case.to_dict()``, a documented public format), so that the tests can hand the same
numbers to both codes.

What is derived here, in the scaling of model.md Sec. 1 (``tau = omega_h t``, ``h_bar = h/b``,
``U_bar = U/(omega_h b)``, ``L_h = L/(m omega_h^2 b)``, ``M_alpha = M/(m omega_h^2 b^2)``,
``mu = m/(pi rho b^2)``), with ``c = chord * b`` and ``x_f = b (1 + a)``:

Eq. (1), plunge ``h`` down, pitch ``alpha`` nose up::

    beta h'' + x_alpha alpha'' + zeta_h h' + h + delta h^3 - kappa v         = -L_h
    x_alpha h'' + r^2 alpha'' + zeta_alpha alpha' + gamma^2 r^2 (alpha + b3 alpha^3) = M_alpha
    eta v' + v/lambda + kappa h' = 0

Eq. (2) made dimensionless term by term (``arm = x_f/b - chord/2``, ``lever = 3 chord/4 - x_f/b``,
``e = x_f/c - 1/4``, ``w = h' + U alpha + lever alpha'``)::

    L_h = (1/mu)(h'' - arm alpha'') + (U/mu) alpha' + (chord U/mu) w
    M_alpha = (arm/mu)(h'' - arm alpha'') - alpha''/(8 mu) - (lever U/mu) alpha'
              + (e chord^2 U/mu) w - (chord^3/16)(U/mu) alpha'

(for chord = 2: arm = a, lever = 1/2 - a, e chord^2 = 2 a + 1, the last term ``-U alpha'/(2 mu)``).

Theodorsen's loads with Wagner's function in R.T. Jones' form, model.md Sec. 4, the Duhamel integral
realised *diagonally*: with ``phi(s) = 1 - A1 exp(-b1 s) - A2 exp(-b2 s)`` and ``s = U tau``,
integration by parts gives ``Q_eff = phi(0) Q + A1 b1 y1 + A2 b2 y2`` with
``y_i(s) = int exp(-b_i (s - sigma)) Q(sigma) d sigma``, i.e. ``y_i' = U (Q - b_i y_i)`` in tau.
(model.md allows any realisation; these ``y1, y2`` are this code's own coordinates, so the lag
states are never compared with aeroharvest's ``x1, x2``, and a case's initial lag values are not
carried over: its cycles start with the lag states at rest.)

The circuit is eliminated in the frequency domain for the impedance: ``v = -kappa lambda s h /
(eta lambda s + 1)`` adds ``kappa^2 lambda s / (eta lambda s + 1)`` to the plunge stiffness.

Flutter is found twice, by two different roots: the first zero of the largest real part of the
oscillatory eigenvalues of ``A(U)`` (each eigenvalue refined by shift-and-invert, which keeps them
accurate when the electrical pole ``-1/(eta lambda)`` is at 1e14), by ``brentq``; and Newton on
``det Z(i omega, U) = 0`` in ``(U, omega)``. Limit cycles are closed by shooting on SciPy's DOP853
(``scipy.optimize.root``), the mean powers of Eq. (4) integrated as extra quadrature states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, root

#: R.T. Jones' approximation of Wagner's function: A1, b1, A2, b2 (model.md Sec. 4).
JONES = (0.165, 0.0455, 0.335, 0.3)


@dataclass(frozen=True)
class Section:
    """A section's dimensionless parameters (the names of model.md Sec. 2-4)."""

    beta: float
    x_alpha: float
    r_alpha: float
    gamma: float
    zeta_h: float
    zeta_alpha: float
    model: str  # "quasi-steady" or "unsteady"
    mu: float
    a: float
    delta: float = 0.0
    pitch_cubic: float = 0.0
    chord: float = 2.0  # c / b (quasi-steady only; model.md's canonical reading c = 2b)
    last_term: bool = True  # Eq. (2)'s -(1/16) rho U c^3 pi alpha_dot (quasi-steady only)
    wagner: tuple[float, float, float, float] = JONES
    kappa: float | None = None
    lam: float | None = None
    eta: float | None = None

    @classmethod
    def from_dict(cls, data: dict) -> Section:
        """From the layout of ``Case.to_dict()``; only plain, smooth stiffness terms are known here."""
        s, aero = data["structure"], data["aero"]
        stiffness = data.get("stiffness", {})
        allowed = {"plunge": {"cubic"}, "pitch": {"cubic"}}
        for dof, terms in stiffness.items():
            extra = set(terms) - allowed.get(dof, set())
            if extra:
                raise NotImplementedError(f"stiffness.{dof}: {sorted(extra)}")
        harvester = data.get("harvester") or {}
        wagner = tuple(
            aero.get(f"wagner_{name}", default)
            for name, default in zip(("A1", "b1", "A2", "b2"), JONES, strict=True)
        )
        return cls(
            beta=s["beta"],
            x_alpha=s["x_alpha"],
            r_alpha=s["r_alpha"],
            gamma=s["gamma"],
            zeta_h=s["zeta_h"],
            zeta_alpha=s["zeta_alpha"],
            delta=s.get("delta", 0.0) + stiffness.get("plunge", {}).get("cubic", 0.0),
            pitch_cubic=stiffness.get("pitch", {}).get("cubic", 0.0),
            model=aero["model"],
            mu=aero["mu"],
            a=aero["a"],
            chord=aero.get("chord", 2.0),
            last_term=aero.get("extra_pitch_damping", True),
            wagner=wagner,
            kappa=harvester.get("kappa"),
            lam=harvester.get("lam"),
            eta=harvester.get("eta"),
        )

    # --- layout ------------------------------------------------------------------------------

    @property
    def harvester(self) -> bool:
        return self.kappa is not None

    @property
    def lags(self) -> int:
        return 2 if self.model == "unsteady" else 0

    @property
    def labels(self) -> tuple[str, ...]:
        lag = ("y1", "y2") if self.lags else ()
        return ("h", "alpha", "h_dot", "alpha_dot", *lag, *(("v",) if self.harvester else ()))

    @property
    def size(self) -> int:
        return len(self.labels)

    # --- the section's matrices ---------------------------------------------------------------

    @cached_property
    def structural_mass(self) -> np.ndarray:
        return np.array([[self.beta, self.x_alpha], [self.x_alpha, self.r_alpha**2]])

    @cached_property
    def structural_damping(self) -> np.ndarray:
        return np.diag([self.zeta_h, self.zeta_alpha])

    @cached_property
    def structural_stiffness(self) -> np.ndarray:
        return np.diag([1.0, self.gamma**2 * self.r_alpha**2])

    def aero_matrices(self, speed: float):
        """``(Ma, Ca, Ka, Wy, dy)``: the aerodynamic force ``F = (-L_h, M_alpha)`` is
        ``-Ma q'' - Ca q' - Ka q + Wy y`` and the lag states obey ``y' = dy(q, q', y)`` (unsteady);
        ``Wy`` is None for the quasi-steady model."""
        mu, a, u = self.mu, self.a, speed
        if self.model == "quasi-steady":
            cb = self.chord
            arm = (1.0 + a) - cb / 2.0
            lever = 0.75 * cb - (1.0 + a)
            e = (1.0 + a) / cb - 0.25
            # -L_h and M_alpha, coefficient by coefficient of (h'', alpha''), (h', alpha'), (h, alpha)
            mass = np.array([[1.0, -arm], [-arm, arm * arm + 0.125]]) / mu
            lift_rate = np.array([cb * u, u + cb * u * lever]) / mu  # of L_h on (h', alpha')
            moment_rate = (
                np.array(
                    [
                        e * cb**2 * u,
                        -lever * u + e * cb**2 * u * lever - self.last_term * cb**3 / 16 * u,
                    ]
                )
                / mu
            )
            lift_disp = np.array([0.0, cb * u * u]) / mu
            moment_disp = np.array([0.0, e * cb**2 * u * u]) / mu
            damping = np.array([lift_rate, -moment_rate])  # F = -Ca q': -L_h -> +lift
            stiffness = np.array([lift_disp, -moment_disp])
            return mass, damping, stiffness, None
        if self.model != "unsteady":
            raise NotImplementedError(self.model)
        A1, b1, A2, b2 = self.wagner
        phi0 = 1.0 - A1 - A2
        mass = np.array([[1.0, -a], [-a, a * a + 0.125]]) / mu
        # non-circulatory rate terms: -L_h has -(U/mu) alpha', M_alpha has -(U/mu)(1/2 - a) alpha'
        noncirculatory = np.array([[0.0, u], [0.0, u * (0.5 - a)]]) / mu
        weights = 2.0 * u / mu * np.array([-1.0, a + 0.5])  # F_circ = weights * Q_eff
        downwash_rate = np.array([1.0, 0.5 - a])  # Q = downwash_rate . q' + U alpha
        downwash_disp = np.array([0.0, u])
        damping = noncirculatory - phi0 * np.outer(weights, downwash_rate)
        stiffness = -phi0 * np.outer(weights, downwash_disp)
        lag_weights = np.outer(weights, [A1 * b1, A2 * b2])
        return mass, damping, stiffness, lag_weights

    def state_matrix(self, speed: float) -> np.ndarray:
        """``A(U)`` of ``y' = A y + g(y)`` in the state order of :attr:`labels`."""
        n = self.size
        mass, damping, stiffness, lag_weights = self.aero_matrices(speed)
        total = self.structural_mass + mass
        inverse = np.linalg.inv(total)
        matrix = np.zeros((n, n))
        matrix[0:2, 2:4] = np.eye(2)
        matrix[2:4, 0:2] = -inverse @ (self.structural_stiffness + stiffness)
        matrix[2:4, 2:4] = -inverse @ (self.structural_damping + damping)
        if self.lags:
            _, b1, _, b2 = self.wagner
            matrix[2:4, 4:6] = inverse @ lag_weights
            # y_i' = U (Q - b_i y_i), Q = h' + U alpha + (1/2 - a) alpha'
            for i, b in enumerate((b1, b2)):
                matrix[4 + i, 1] = speed * speed
                matrix[4 + i, 2] = speed
                matrix[4 + i, 3] = speed * (0.5 - self.a)
                matrix[4 + i, 4 + i] = -speed * b
        if self.harvester:
            k = n - 1
            matrix[2:4, k] = inverse @ np.array([self.kappa, 0.0])  # -kappa v on the left
            matrix[k, 2] = -self.kappa / self.eta
            matrix[k, k] = -1.0 / (self.eta * self.lam)
        return matrix

    def nonlinear_rates(self) -> np.ndarray:
        """``M^-1`` applied to the restoring terms: q'' gains ``-M^-1 (delta h^3, k b3 alpha^3)``."""
        mass, *_ = self.aero_matrices(0.0)
        inverse = np.linalg.inv(self.structural_mass + mass)
        return -inverse * np.array([self.delta, self.gamma**2 * self.r_alpha**2 * self.pitch_cubic])

    def impedance(self, s: complex, speed: float) -> np.ndarray:
        """``Z(s, U)`` of the 2-DOF section with the lag states and the circuit eliminated."""
        mass, damping, stiffness, lag_weights = self.aero_matrices(speed)
        z = (
            (self.structural_mass + mass) * s * s
            + (self.structural_damping + damping) * s
            + self.structural_stiffness
            + stiffness
        ).astype(complex)
        if self.lags:
            _, b1, _, b2 = self.wagner
            # y_i = U Q / (s + U b_i), Q = (h' + U alpha + (1/2 - a) alpha') -> (s, U + (1/2 - a) s)
            downwash = np.array([s, speed + (0.5 - self.a) * s])
            gains = np.array([speed / (s + speed * b1), speed / (s + speed * b2)])
            z -= lag_weights @ gains[:, None] * downwash[None, :]
        if self.harvester:
            z[0, 0] += self.kappa**2 * self.lam * s / (self.eta * self.lam * s + 1.0)
        return z

    def forced_response(
        self,
        omega: float,
        speed: float,
        *,
        plunge_force: float = 0.0,
        base_acceleration: float = 0.0,
    ) -> dict[str, complex]:
        """Complex amplitudes of the steady response to ``f cos(W tau)`` on the plunge and a mount
        accelerating as ``a cos(W tau)``, written in *absolute* coordinates ``Q = q + (h_b, 0)``,
        ``h_b = -a / W^2`` (the mount's displacement): the inertia and the air act on ``Q``, the
        springs, dampers and the circuit on ``Q - (h_b, 0)``. Returns ``h`` (relative to the
        mount), ``alpha`` and ``v``."""
        s = 1j * omega
        elastic = (self.structural_damping * s + self.structural_stiffness).astype(complex)
        if self.harvester:
            elastic[0, 0] += self.kappa**2 * self.lam * s / (self.eta * self.lam * s + 1.0)
        mount = np.array([-base_acceleration / omega**2, 0.0], dtype=complex)
        force = np.array([plunge_force, 0.0], dtype=complex) + elastic @ mount
        absolute = np.linalg.solve(self.impedance(s, speed), force)
        h, alpha = absolute - mount
        out = {"h": h, "alpha": alpha}
        if self.harvester:
            out["v"] = -self.kappa * s * h / (s * self.eta + 1.0 / self.lam)
        return out

    # --- eigenvalues -------------------------------------------------------------------------

    def eigenvalues(self, speed: float) -> np.ndarray:
        """The eigenvalues of ``A(U)``, each finite one refined twice by shift-and-invert.

        Plain ``eig`` is accurate to ``eps ||A||``, and ``||A||`` is ``1/(eta lambda)`` (2.7e14 at
        ``lambda = 1e-6``). Near a shift ``sigma`` at distance ``d`` from an eigenvalue,
        ``(A - sigma)^-1`` has it as its largest eigenvalue, accurate to ``eps d``. The electrical
        pole beyond 1e6 is kept as plain eig gives it (real and negative, by Gershgorin's theorem:
        its disc, centred at ``-1/(eta lambda)`` of radius ``kappa/eta``, lies in the left half
        plane).
        """
        matrix = self.state_matrix(speed)
        values = np.linalg.eigvals(matrix)
        identity = np.eye(len(matrix))
        refined = values.astype(complex)
        for j, value in enumerate(values):
            if abs(value) > 1e6:
                continue
            estimate = complex(value)
            for _ in range(2):
                offset = 1e-4 * (1.0 + abs(estimate)) * (1 + 1j) / math.sqrt(2)
                shift = estimate + offset
                inverse = np.linalg.inv(matrix - shift * identity)
                mus = np.linalg.eigvals(inverse)
                estimate = shift + 1.0 / mus[np.argmax(np.abs(mus))]
            refined[j] = estimate
        return refined

    def growth_rate(self, speed: float) -> tuple[float, complex]:
        """The largest real part among the oscillatory eigenvalues (Im > 0), and that eigenvalue."""
        values = self.eigenvalues(speed)
        oscillatory = values[values.imag > 1e-7]
        if len(oscillatory) == 0:  # every mode real: no flutter mode at this speed
            return -math.inf, complex(math.nan)
        critical = oscillatory[np.argmax(oscillatory.real)]
        return float(critical.real), complex(critical)

    # --- flutter ---------------------------------------------------------------------------

    def flutter_by_eigenvalues(
        self, max_speed: float = 10.0, points: int = 200
    ) -> tuple[float, float]:
        """First zero of the oscillatory growth rate on ``(0, max_speed]``, by ``brentq``."""
        speeds = np.linspace(max_speed / points, max_speed, points)
        rates = [self.growth_rate(u)[0] for u in speeds]
        if rates[0] >= 0:
            raise ValueError("unstable at the first speed of the scan")
        k = next((i for i, r in enumerate(rates) if r > 0), None)
        if k is None:
            raise ValueError(f"no flutter up to {max_speed}")
        speed = brentq(
            lambda u: self.growth_rate(u)[0],
            speeds[k - 1],
            speeds[k],
            xtol=1e-15,
            rtol=4 * np.finfo(float).eps,
            maxiter=200,
        )
        return speed, self.growth_rate(speed)[1].imag

    def flutter_by_impedance(self, speed: float, frequency: float) -> tuple[float, float]:
        """``det Z(i omega, U) = 0`` solved for ``(U, omega)`` by Newton from a nearby guess,
        with a complex-step free Jacobian (central differences, then a final Newton polish)."""

        def det(x):
            return np.linalg.det(self.impedance(1j * x[1], x[0]))

        def residual(x):
            d = det(x)
            return np.array([d.real, d.imag])

        x = np.array([speed, frequency], dtype=float)
        for _ in range(30):
            f = residual(x)
            jac = np.empty((2, 2))
            for j in range(2):
                step = np.zeros(2)
                step[j] = 1e-6 * max(1.0, abs(x[j]))
                jac[:, j] = (residual(x + step) - residual(x - step)) / (2 * step[j])
            dx = np.linalg.solve(jac, -f)
            x = x + dx
            if np.all(np.abs(dx) <= 1e-16 * np.abs(x)):
                break
        return float(x[0]), float(x[1])

    def divergence_speed(self) -> float:
        """Static divergence (model.md, c = 2b): ``det(K_s + K_a(U)) = 0``, a closed form."""
        return self.gamma * self.r_alpha * math.sqrt(self.mu / (2.0 * (self.a + 0.5)))

    # --- time domain -------------------------------------------------------------------------

    def rhs(self, speed: float):
        """``f(t, y)`` of the nonlinear section, with three quadrature states appended:
        ``int h'^2``, ``int alpha'^2``, ``int v^2`` (Eq. (4) before their coefficients)."""
        matrix = self.state_matrix(speed)
        rates = self.nonlinear_rates()
        n = self.size
        voltage = n - 1 if self.harvester else None

        def f(_t, z):
            y = z[:n]
            out = np.empty(n + 3)
            out[:n] = matrix @ y
            out[2:4] += rates @ np.array([y[0] ** 3, y[1] ** 3])
            out[n] = y[2] ** 2
            out[n + 1] = y[3] ** 2
            out[n + 2] = y[voltage] ** 2 if voltage is not None else 0.0
            return out

        return f

    def initial_state(self, initial: dict) -> np.ndarray:
        """The case's mechanical and electrical initial values; lag states at rest (their
        coordinates are this code's own)."""
        y = np.zeros(self.size)
        for i, label in enumerate(self.labels):
            if label in ("h", "alpha", "h_dot", "alpha_dot", "v"):
                y[i] = initial.get(label, 0.0)
        return y


@dataclass(frozen=True)
class Cycle:
    period: float
    amplitude: dict[str, float]
    power: dict[str, float]
    residual: float


def _tolerances(section: Section, scale: np.ndarray, rtol: float):
    atol = rtol * np.concatenate([np.maximum(scale, 1e-300), [1.0, 1.0, 1.0]])
    return {"method": "DOP853", "rtol": rtol, "atol": atol}


def _section_crossing(_t, z):
    """The Poincare section ``alpha' = 0``, crossed falling (at a maximum of ``alpha``)."""
    return z[3]


_section_crossing.direction = -1.0


def _settle(section: Section, f, initial: dict, *, settled: float, max_time: float):
    """Integrate from ``initial`` (DOP853, rtol 1e-10) in chunks of 500 until two consecutive
    maxima of ``alpha`` differ by less than ``settled`` relative to the last.

    Returns the last chunk's run, the state at the last maximum and the time since the one
    before (the shooting's guess). A motion that decays is refused.
    """
    n = section.size
    coarse = _tolerances(section, np.ones(n), 1e-10)
    z, t0, times, maxima, start = (
        np.concatenate([section.initial_state(initial), np.zeros(3)]),
        0.0,
        [],
        [],
        None,
    )
    while True:
        if t0 >= max_time:
            raise RuntimeError(f"not settled by t = {max_time:g}")
        run = solve_ivp(f, (t0, t0 + 500.0), z, events=_section_crossing, **coarse)
        if not run.success:
            raise RuntimeError(run.message)
        times += list(run.t_events[0])
        maxima += [e[1] for e in run.y_events[0]]
        if len(run.y_events[0]):
            start = run.y_events[0][-1][:n]
        z, t0 = run.y[:, -1], run.t[-1]
        if len(maxima) >= 3:
            change = abs(maxima[-1] - maxima[-2]) / abs(maxima[-1])
            if maxima[-1] < 1e-6 and maxima[-1] < maxima[-2]:
                raise RuntimeError("the motion decays: no cycle")
            if change < settled:
                return run, start, times[-1] - times[-2]


def _shoot(f, n: int, scale: np.ndarray, options: dict, start: np.ndarray, period: float):
    """Solve ``phi_T(y) = y`` for the state ``y`` on the section and ``T`` with
    ``scipy.optimize.root``, from ``start`` and ``period``.

    Returns ``(y, T, closure)``, the closure being the largest scaled residual at the solution.
    """
    free = [i for i in range(n) if i != 3]  # alpha' = 0 on the section

    def state(x):
        y = np.zeros(n)
        y[free] = x[:-1]
        return y

    def residual(x):
        y = state(x)
        end = solve_ivp(f, (0.0, x[-1]), np.concatenate([y, np.zeros(3)]), **options).y[:n, -1]
        return (end - y) / scale

    guess = np.concatenate([start[free], [period]])
    solution = root(residual, guess, method="hybr", options={"xtol": 1e-14})
    x = solution.x
    closure = float(np.max(np.abs(residual(x))))
    return state(x), float(x[-1]), closure


def _amplitudes(section: Section, f, orbit, period: float) -> dict[str, float]:
    """Half the peak-to-peak of each state over the cycle (lag states excepted), the extremes
    located where the state's own rate vanishes, by ``brentq`` on the dense output."""
    n = section.size
    samples = np.linspace(0.0, period, 4001)
    values = orbit.sol(samples)[:n]

    def rate(i):
        return lambda t: f(t, orbit.sol(t))[i]

    amplitude = {}
    for i, label in enumerate(section.labels):
        if label in ("y1", "y2"):
            continue
        extremes = []
        for pick in (np.argmax, np.argmin):
            k = int(pick(values[i]))
            lo, hi = samples[max(k - 2, 0)], samples[min(k + 2, len(samples) - 1)]
            g = rate(i)
            if g(lo) * g(hi) < 0:
                t = brentq(g, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps)
                extremes.append(orbit.sol(t)[i])
            else:  # an extreme at the ends of the sampled period: it is the section's point
                extremes.append(values[i, k])
        amplitude[label] = 0.5 * (extremes[0] - extremes[1])
    return amplitude


def _mean_powers(section: Section, orbit, period: float) -> dict[str, float]:
    """The mean powers over one period, from the quadrature states at its end."""
    n = section.size
    totals = orbit.y[n:, -1] / period
    power = {"P_h": section.zeta_h * totals[0], "P_alpha": section.zeta_alpha * totals[1]}
    if section.harvester:
        power["P_e"] = totals[2] / section.lam
    return power


def limit_cycle(
    section: Section,
    speed: float,
    initial: dict,
    *,
    settled: float = 1e-4,
    max_time: float = 20_000.0,
    rtol: float = 1e-12,
) -> Cycle:
    """The limit cycle reached from ``initial``, closed by shooting.

    Integrate (DOP853, rtol 1e-10) in chunks until two consecutive maxima of ``alpha`` (where
    ``alpha' = 0`` falling: the Poincare section) differ by less than ``settled`` relative to the
    last, take the last one and the time since the one before as the guess, then solve
    ``phi_T(y) = y`` for the state on the section and ``T`` with ``scipy.optimize.root``. A motion
    that decays (or a solution on the equilibrium, which is periodic with any ``T``) is refused.
    Amplitudes are half the peak-to-peak of each state over the cycle (extremes located where the
    state's own rate vanishes, by ``brentq`` on the dense output); the mean powers are the
    quadrature states over one period.
    """
    n = section.size
    f = section.rhs(speed)
    run, start, guess = _settle(section, f, initial, settled=settled, max_time=max_time)
    scale = np.maximum(np.abs(run.y[:n]).max(axis=1), 1e-8)
    options = _tolerances(section, scale, rtol)
    y0, period, closure = _shoot(f, n, scale, options, start, guess)
    if np.max(np.abs(y0[:2]) / scale[:2]) < 1e-3:
        raise RuntimeError("shooting fell onto the equilibrium")
    orbit = solve_ivp(
        f, (0.0, period), np.concatenate([y0, np.zeros(3)]), dense_output=True, **options
    )
    return Cycle(
        period=period,
        amplitude=_amplitudes(section, f, orbit, period),
        power=_mean_powers(section, orbit, period),
        residual=closure,
    )
