"""The assembled first-order system of Eq. (3): ``y' = A(U) y + sum_t g_t phi_t(y[k_t])``.

The state layout is the case's (:attr:`Case.state_labels`):
``(h, alpha, h_dot, alpha_dot[, x1, x2][, v])``. With ``q = (h, alpha)`` and the parts' internal
states ``z`` (aerodynamic lag, voltage), each part contributing a :class:`LinearLoads`::

    M q'' = -K q - C q' + sum(output_i z_i) - sum_t c_t phi_t(q_{d_t}) e_{d_t},
    z_i'  = input_displacement_i q + input_velocity_i q' + dynamics_i z_i,

with ``M, C, K`` the structural matrices plus the parts', and the structural nonlinearities
(:mod:`~aeroharvest.model.nonlinearity`) as restoring terms ``c_t phi_t`` on degree of freedom
``d_t``. As a :class:`~aeroharvest.integrators.vector_field.VectorField`, each is a term
``g_t phi_t(y[k_t])`` with ``g_t = -M^{-1} c_t e_{d_t}`` on the rate rows (the mass matrix does not
depend on ``U``, so neither do the terms). Polynomial terms do not enter ``A``: the linearisation at
the origin, and so the linear flutter (Hopf) speed, is that of the linear section.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from aeroharvest.integrators.vector_field import FieldStack, Term, VectorField, signature_of
from aeroharvest.model.case import Case
from aeroharvest.model.forcing import FORCING_LABELS, FORCING_START, drive, forcing_columns
from aeroharvest.model.loads import LinearLoads, impedance_doc, speed_expansion
from aeroharvest.model.nonlinearity import RestoringTerm, restoring_terms


@functools.lru_cache(maxsize=4096)
def _aerodynamic_loads(aero, speed: float) -> LinearLoads:
    """The aerodynamic loads, remembered: the points of a sweep often share their aerodynamics.

    Parameters are frozen (hashable) and the arrays are made read-only, so sharing is safe.
    """
    loads = aero.loads(speed)
    return loads.read_only()


def _append(loads: LinearLoads, part: LinearLoads) -> LinearLoads:
    """``loads`` with ``part`` added, its internal states after those already there."""
    m, k = loads.internal_state_count, part.internal_state_count
    dynamics = np.zeros((m + k, m + k))
    dynamics[:m, :m] = loads.dynamics
    dynamics[m:, m:] = part.dynamics
    return LinearLoads(
        mass=loads.mass + part.mass,
        damping=loads.damping + part.damping,
        stiffness=loads.stiffness + part.stiffness,
        output=np.hstack([loads.output, part.output]),
        input_displacement=np.vstack([loads.input_displacement, part.input_displacement]),
        input_velocity=np.vstack([loads.input_velocity, part.input_velocity]),
        dynamics=dynamics,
    )


@functools.lru_cache(maxsize=4096)
def section_loads(structure, aero, speed: float) -> LinearLoads:
    """Structure plus aerodynamics at ``speed``, remembered: the points of a sweep often share
    both. Parameters are frozen (hashable) and the arrays read-only, so sharing is safe."""
    loads = _append(
        LinearLoads(
            mass=structure.mass_matrix(),
            damping=structure.damping_matrix(),
            stiffness=structure.stiffness_matrix(),
        ),
        _aerodynamic_loads(aero, speed),
    )
    return loads.read_only()


def assemble_state_matrix(
    loads: LinearLoads, *, kinematics: bool = True, inverse_mass: np.ndarray | None = None
) -> np.ndarray:
    """``A`` from the combined loads on the section; every array may carry leading (stack) axes.

    ``kinematics`` puts the identity ``q' = q'`` in; without it the result is a coefficient of
    ``A``'s expansion in ``U`` (the mass, and so ``inverse_mass``, does not depend on ``U``).
    """
    if inverse_mass is None:
        inverse_mass = np.linalg.inv(loads.mass)
    m = loads.dynamics.shape[-1]
    stack = loads.mass.shape[:-2]
    matrix = np.zeros(stack + (4 + m, 4 + m))
    if kinematics:
        matrix[..., 0:2, 2:4] = np.eye(2)
    matrix[..., 2:4, 0:2] = -inverse_mass @ loads.stiffness
    matrix[..., 2:4, 2:4] = -inverse_mass @ loads.damping
    matrix[..., 2:4, 4:] = inverse_mass @ loads.output
    matrix[..., 4:, 0:2] = loads.input_displacement
    matrix[..., 4:, 2:4] = loads.input_velocity
    matrix[..., 4:, 4:] = loads.dynamics
    return matrix


@dataclass(frozen=True)
class AeroelasticSystem:
    """Linear state matrix, nonlinear terms and impedance of a :class:`Case` (see the module docstring).

    Parameters
    ----------
    case : Case
        The case assembled.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> system = ah.AeroelasticSystem(ah.load_case("seed-quasi-steady"))
    >>> system.size, system.labels, system.index("v")
    (5, ('h', 'alpha', 'h_dot', 'alpha_dot', 'v'), 4)
    >>> system.state_matrix(2.0).shape
    (5, 5)
    """

    case: Case

    @property
    def labels(self) -> tuple[str, ...]:
        """State labels, in the order of the state vector.

        Returns
        -------
        tuple of str
            The case's state labels.
        """
        return self.case.state_labels

    @property
    def size(self) -> int:
        """Number of states.

        Returns
        -------
        int
            The length of the state vector.
        """
        return len(self.labels)

    def index(self, label: str) -> int:
        """Position of a state in the state vector.

        Parameters
        ----------
        label : str
            A state label.

        Returns
        -------
        int
            Its index in the state vector.
        """
        return self.labels.index(label)

    def parts(self, speed: float) -> list[LinearLoads]:
        """Return the loads of every part at ``speed``, in state order (aerodynamics, then harvester).

        Parameters
        ----------
        speed : float
            ``U/(omega_h b)``.

        Returns
        -------
        list of LinearLoads
            One per part with loads.
        """
        parts = [_aerodynamic_loads(self.case.aero, float(speed))]
        if self.case.harvester is not None:
            parts.append(self.case.harvester.loads())
        return parts

    def combined_loads(self, speed: float) -> LinearLoads:
        """Structure and every part at ``speed`` as one :class:`LinearLoads`.

        The internal states of the parts are concatenated in state order.

        Parameters
        ----------
        speed : float
            ``U/(omega_h b)``.

        Returns
        -------
        LinearLoads
            Mass, damping, stiffness and the internal states' dynamics.
        """
        loads = section_loads(self.case.structure, self.case.aero, float(speed))
        if self.case.harvester is not None:
            loads = _append(loads, self.case.harvester.loads())
        return loads

    def mass_matrix(self) -> np.ndarray:
        """Total mass matrix on ``(h, alpha)``: structure plus apparent mass.

        Returns
        -------
        numpy.ndarray
            2x2, on ``(h, alpha)``.
        """
        # the same sum as section_loads', remembered there for sections a sweep shares
        return section_loads(self.case.structure, self.case.aero, 0.0).mass.copy()

    def state_matrix(self, speed: float) -> np.ndarray:
        """The linear state matrix ``A(U)`` of Eq. (3) at one speed.

        Parameters
        ----------
        speed : float
            ``U/(omega_h b)``.

        Returns
        -------
        numpy.ndarray
            ``(n, n)``, in state order.
        """
        return assemble_state_matrix(self.combined_loads(speed))

    def state_matrix_coefficients(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A0, A1, A2)`` with ``A(U) = A0 + U A1 + U^2 A2`` (exact: ``A`` is quadratic in ``U``).

        Lets a whole range of speeds be assembled at once, as a stack.

        Returns
        -------
        tuple of numpy.ndarray
            ``(A0, A1, A2)``, each ``(n, n)``.
        """
        return speed_expansion(self.state_matrix)

    def state_matrices(self, speeds: np.ndarray) -> np.ndarray:
        """``A(U)`` for every speed in ``speeds``, stacked.

        Parameters
        ----------
        speeds : numpy.ndarray
            Speeds ``U/(omega_h b)``.

        Returns
        -------
        numpy.ndarray
            Shape ``(len(speeds), n, n)``.
        """
        a0, a1, a2 = self.state_matrix_coefficients()
        u = np.asarray(speeds, dtype=float)[:, None, None]
        return a0 + u * a1 + u**2 * a2

    @functools.cached_property
    def restoring_terms(self) -> tuple[RestoringTerm, ...]:
        """The structural nonlinearities as restoring terms on ``h`` and ``alpha``."""
        return restoring_terms(self.case.structure, self.case.stiffness)

    @functools.cached_property
    def terms(self) -> tuple[Term, ...]:
        """The nonlinear terms of the vector field (independent of the speed)."""
        terms = []
        if not self.restoring_terms:
            return ()
        mass = self.mass_matrix()
        rates = [self.index("h_dot"), self.index("alpha_dot")]
        for restoring in self.restoring_terms:
            force = np.zeros(2)
            force[("h", "alpha").index(restoring.state)] = -restoring.coefficient
            vector = np.zeros(self.size)
            vector[rates] = np.linalg.solve(mass, force)
            terms.append(
                Term(index=self.index(restoring.state), vector=vector, shape=restoring.shape)
            )
        return tuple(terms)

    @property
    def signature(self) -> tuple:
        """The vector field's signature (size and terms): cases that share it share kernels.

        Returns
        -------
        tuple
            Size and terms of the vector field.
        """
        return signature_of(self.size, self.terms)

    def vector_field(self, speed: float) -> VectorField:
        """The right-hand side at one speed: ``A(U) y`` plus the nonlinear terms.

        Parameters
        ----------
        speed : float
            ``U/(omega_h b)``.

        Returns
        -------
        VectorField
            What the integrators take.
        """
        return VectorField(matrix=self.state_matrix(speed), terms=self.terms)

    def vector_fields(self, speeds: np.ndarray) -> FieldStack:
        """The right-hand sides at every speed in ``speeds``, stacked (for the batch kernels).

        Parameters
        ----------
        speeds : numpy.ndarray
            Speeds ``U/(omega_h b)``.

        Returns
        -------
        FieldStack
            One vector field per speed.
        """
        template = VectorField(matrix=np.zeros((self.size, self.size)), terms=self.terms)
        return FieldStack.repeat(template, self.state_matrices(speeds))

    @property
    def driven_labels(self) -> tuple[str, ...]:
        """The states a time-domain run integrates: :attr:`labels`, then with a forcing its phase.

        Returns
        -------
        tuple of str
            The labels, followed by ``forcing_cos, forcing_sin`` for a case with ``forcing``.
        """
        return self.labels + (FORCING_LABELS if self.case.forcing is not None else ())

    def forcing_columns(self, speed: float) -> np.ndarray:
        """The forcing's columns ``B`` on ``(cos, sin)`` of its phase, in state order.

        Parameters
        ----------
        speed : float
            ``U/(omega_h b)``.

        Returns
        -------
        numpy.ndarray
            ``(n, 2)``; zero for a case without forcing.
        """
        if self.case.forcing is None:
            return np.zeros((self.size, 2))
        return forcing_columns(
            self.case.forcing,
            total_mass=self.mass_matrix(),
            structure_mass=self.case.structure.mass_matrix(),
            aero=self.parts(speed)[0],
            size=self.size,
        )

    def driven_field(self, speed: float) -> VectorField:
        """What a time-domain run integrates: :meth:`vector_field`, forced where the case is.

        With a ``forcing``, its phase states and columns are added (:mod:`~aeroharvest.model.forcing`).

        Parameters
        ----------
        speed : float
            ``U/(omega_h b)``.

        Returns
        -------
        VectorField
            Of :attr:`driven_labels`.
        """
        field = self.vector_field(speed)
        forcing = self.case.forcing
        if forcing is None:
            return field
        matrix = drive(field.matrix, self.forcing_columns(speed), forcing)
        return VectorField(matrix=matrix, terms=self.driven_terms)

    @functools.cached_property
    def driven_terms(self) -> tuple[Term, ...]:
        """The nonlinear terms in the layout of :attr:`driven_labels`."""
        extra = len(self.driven_labels) - self.size
        if not extra:
            return self.terms
        return tuple(
            Term(index=t.index, vector=np.concatenate([t.vector, np.zeros(extra)]), shape=t.shape)
            for t in self.terms
        )

    def driven_state(self, state: np.ndarray | None = None) -> np.ndarray:
        """A start in the layout of :attr:`driven_labels`.

        Parameters
        ----------
        state : numpy.ndarray, optional
            The section's states (the forcing's phase then starts at 0) or all of
            :attr:`driven_labels`; default the case's initial conditions.

        Returns
        -------
        numpy.ndarray
            Shape ``(len(driven_labels),)``.
        """
        y0 = self.initial_state() if state is None else np.asarray(state, dtype=float)
        if y0.shape == (self.size,) and self.case.forcing is not None:
            y0 = np.concatenate([y0, FORCING_START])
        return y0

    def initial_state(self) -> np.ndarray:
        """The case's initial conditions in state order.

        Returns
        -------
        numpy.ndarray
            Shape ``(n,)``.
        """
        # States with no initial condition (Peters' inflow lags) start at 0.
        return np.array(
            [getattr(self.case.initial, name, 0.0) for name in self.labels], dtype=float
        )

    @impedance_doc(
        """Reduced 2x2 impedance ``Z(s)`` on ``(h, alpha)`` with every internal state eliminated.

        ``det Z(s) = 0`` exactly at the eigenvalues of ``A(U)`` that belong to the section's modes.
        Rational in ``s`` and free of the electrical time-scale's bad scaling. Also returns ``dZ/ds``."""
    )
    def impedance(self, s: complex, speed: float) -> tuple[np.ndarray, np.ndarray]:

        structure = self.case.structure
        value = (
            structure.mass_matrix() * s**2
            + structure.damping_matrix() * s
            + structure.stiffness_matrix()
        ).astype(complex)
        slope = (2.0 * structure.mass_matrix() * s + structure.damping_matrix()).astype(complex)
        # The aerodynamic model's own impedance (exact for frequency-domain models), the harvester's.
        contributions = [self.case.aero.impedance(s, float(speed))]
        if self.case.harvester is not None:
            contributions.append(self.case.harvester.loads().impedance(s))
        for part_value, part_slope in contributions:
            value = value + part_value
            slope = slope + part_slope
        return value, slope

    def characteristic(self, s: complex, speed: float) -> tuple[complex, complex]:
        """``det Z(s)`` and its derivative with respect to ``s``.

        Parameters
        ----------
        s : complex
            The Laplace variable (over ``omega_h``).
        speed : float
            ``U/(omega_h b)``.

        Returns
        -------
        value : complex
            ``det Z(s)``.
        slope : complex
            Its derivative with respect to ``s``.
        """
        z, dz = self.impedance(s, speed)
        value = z[0, 0] * z[1, 1] - z[0, 1] * z[1, 0]
        slope = dz[0, 0] * z[1, 1] + z[0, 0] * dz[1, 1] - dz[0, 1] * z[1, 0] - z[0, 1] * dz[1, 0]
        return complex(value), complex(slope)
