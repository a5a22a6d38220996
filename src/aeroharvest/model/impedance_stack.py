"""The reduced impedance ``Z(s, U)`` of many cases at once, vectorised over cases.

Every matrix of the assembled model is a polynomial of degree at most 2 in the speed ``U``
(aerodynamic damping and lag rates grow as ``U``, aerodynamic stiffness as ``U^2``), so each case
is stored as three coefficient stacks, and ``Z``, ``dZ/ds`` and ``dZ/dU`` are evaluated for all cases
in a handful of array operations. All cases must share one state layout (one aerodynamic model,
harvester present or not in all), as the points of a sweep do.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from aeroharvest.model.case import Case, distinct
from aeroharvest.model.harvester import Harvester
from aeroharvest.model.loads import LinearLoads, speed_expansion
from aeroharvest.model.system import assemble_state_matrix, section_loads

_FIELDS = LinearLoads.FIELDS

#: ``(X0, X1, X2)`` of ``X(U) = X0 + U X1 + U^2 X2``.
Coefficients = tuple[np.ndarray, np.ndarray, np.ndarray]


def _coefficients(parts: Iterable[np.ndarray]) -> Coefficients:
    """The three coefficients ``parts`` (exactly three) as a :data:`Coefficients`."""
    c0, c1, c2 = parts
    return c0, c1, c2


def _harvesters(cases: list[Case]) -> list[Harvester]:
    """The cases' harvesters: every case has one, or none has (they share one state layout)."""
    return [case.harvester for case in cases if case.harvester is not None]


def _append_constant(
    coefficients: dict[str, Coefficients], stacked: LinearLoads
) -> dict[str, Coefficients]:
    """Append a speed-independent part (its loads stacked over the cases) to stacked coefficients,
    as :func:`aeroharvest.model.system._append` does for one case."""
    part = {name: getattr(stacked, name) for name in _FIELDS}
    out: dict[str, Coefficients] = {}
    for name in ("mass", "damping", "stiffness"):
        c0, c1, c2 = coefficients[name]
        out[name] = (c0 + part[name], c1, c2)
    for name, axis in (("output", -1), ("input_displacement", -2), ("input_velocity", -2)):
        zero = np.zeros_like(part[name])
        out[name] = _coefficients(
            np.concatenate([c, p], axis=axis)
            for c, p in zip(coefficients[name], (part[name], zero, zero), strict=True)
        )
    n, m = part["dynamics"].shape[0], coefficients["dynamics"][0].shape[-1]
    k = part["dynamics"].shape[-1]
    dynamics = []
    for c, p in zip(coefficients["dynamics"], (part["dynamics"], None, None), strict=True):
        block = np.zeros((n, m + k, m + k))
        block[:, :m, :m] = c
        if p is not None:
            block[:, m:, m:] = p
        dynamics.append(block)
    out["dynamics"] = _coefficients(dynamics)
    return out


@dataclass(frozen=True, eq=False)
class ImpedanceStack:
    """Coefficients ``X(U) = X0 + U X1 + U^2 X2`` of every matrix, stacked over cases."""

    coefficients: dict[str, Coefficients]

    @classmethod
    def from_cases(cls, cases: list[Case]) -> ImpedanceStack:
        """Stack ``cases`` (one state layout); raises ValueError if the layouts differ.

        The section (structure and aerodynamics) is expanded in ``U`` once per distinct section;
        the harvester, which does not depend on ``U``, is appended to all cases at once.
        """
        layouts = {case.state_labels for case in cases}
        if len(layouts) != 1:
            raise ValueError(f"cases have different state layouts: {sorted(layouts)}")
        where: dict[tuple, int] = {}  # each key hashed once (hashing frozen dataclasses is slow)
        index = np.array([where.setdefault((c.structure, c.aero), len(where)) for c in cases])
        expansions = []
        for structure, aero in where:
            expansions.append(
                {
                    name: speed_expansion(
                        lambda u, s=structure, a=aero, name=name: getattr(
                            section_loads(s, a, u), name
                        )
                    )
                    for name in _FIELDS
                }
            )
        coefficients = {
            name: _coefficients(np.array([e[name][k] for e in expansions])[index] for k in range(3))
            for name in _FIELDS
        }
        harvesters = _harvesters(cases)
        if harvesters:
            coefficients = _append_constant(coefficients, Harvester.stacked_loads(harvesters))
        return cls(coefficients)

    def __len__(self) -> int:
        return self.coefficients["mass"][0].shape[0]

    def take(self, index: np.ndarray) -> ImpedanceStack:
        """The sub-stack of the cases ``index``."""
        return ImpedanceStack(
            {k: _coefficients(c[index] for c in v) for k, v in self.coefficients.items()}
        )

    def state_matrix_coefficients(self) -> Coefficients:
        """``(A0, A1, A2)`` stacked over cases, ``A(U) = A0 + U A1 + U^2 A2``.

        The mass matrix does not depend on ``U``, so each coefficient of ``A`` is the one assembly
        (:func:`assemble_state_matrix`) applied to the matching coefficient of the loads.
        """
        inverse_mass = np.linalg.inv(self.coefficients["mass"][0])
        return _coefficients(
            assemble_state_matrix(
                LinearLoads(**{name: value[k] for name, value in self.coefficients.items()}),
                kinematics=(k == 0),
                inverse_mass=inverse_mass,
            )
            for k in range(3)
        )

    def pencil_coefficients(self) -> tuple[np.ndarray, np.ndarray]:
        """The bordered pencil ``B(s, U)`` whose determinant is ``det(M) det(s I - A(U))``.

        ``B = [[s I - D, -(E_d + E_v s)], [-O, M s^2 + C s + K]]`` on ``(z, q)``, internal states
        first: eliminating them gives ``det B = det(s I - D) det Z(s, U)``. Returns
        ``pencil[case, a, b]`` (``(N, 3, 3, k, k)``, the coefficient of ``s^a U^b``, ``k = 2 + m``)
        and ``det M`` per case (the leading coefficient of ``det B`` in ``s``).
        """
        c = self.coefficients
        n, m = len(self), c["dynamics"][0].shape[-1]
        pencil = np.zeros((n, 3, 3, 2 + m, 2 + m))
        for b in range(3):
            pencil[:, 0, b, :m, :m] = -c["dynamics"][b]
            pencil[:, 0, b, :m, m:] = -c["input_displacement"][b]
            pencil[:, 1, b, :m, m:] = -c["input_velocity"][b]
            pencil[:, 0, b, m:, :m] = -c["output"][b]
            pencil[:, 0, b, m:, m:] = c["stiffness"][b]
            pencil[:, 1, b, m:, m:] = c["damping"][b]
            pencil[:, 2, b, m:, m:] = c["mass"][b]
        pencil[:, 1, 0, :m, :m] += np.eye(m)
        return pencil, np.linalg.det(c["mass"][0])

    def _at(self, name: str, speed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c0, c1, c2 = self.coefficients[name]
        u = speed[:, None, None]
        return c0 + u * c1 + u**2 * c2, c1 + 2.0 * u * c2

    def evaluate(self, s: np.ndarray, speed: np.ndarray):
        """``Z``, ``dZ/ds`` and ``dZ/dU`` (each ``(N, 2, 2)`` complex) at per-case ``s`` and ``U``."""
        s = np.asarray(s, dtype=complex)[:, None, None]
        speed = np.asarray(speed, dtype=float)
        mass, _ = self._at("mass", speed)
        damping, d_damping = self._at("damping", speed)
        stiffness, d_stiffness = self._at("stiffness", speed)
        z = mass * s**2 + damping * s + stiffness
        dz_ds = 2.0 * mass * s + damping
        dz_du = d_damping * s + d_stiffness
        m = self.coefficients["dynamics"][0].shape[-1]
        if m:
            output, d_output = self._at("output", speed)
            dynamics, d_dynamics = self._at("dynamics", speed)
            e_d, d_e_d = self._at("input_displacement", speed)
            e_v, d_e_v = self._at("input_velocity", speed)
            pencil = s * np.eye(m) - dynamics
            drive = e_d + e_v * s
            transfer = np.linalg.solve(pencil, drive)  # R G
            z = z - output @ transfer
            # d(R G)/ds = -R R G + R E_v ;  d(R G)/dU = R F1 R G + R dG/dU
            dz_ds = dz_ds - output @ (np.linalg.solve(pencil, e_v - transfer))
            d_transfer = np.linalg.solve(pencil, d_dynamics @ transfer + d_e_d + d_e_v * s)
            dz_du = dz_du - d_output @ transfer - output @ d_transfer
        return z, dz_ds, dz_du

    def characteristic(self, s: np.ndarray, speed: np.ndarray):
        """``det Z`` and its derivatives in ``s`` and ``U``, per case."""
        z, zs, zu = self.evaluate(s, speed)

        def det(a):
            return a[:, 0, 0] * a[:, 1, 1] - a[:, 0, 1] * a[:, 1, 0]

        def ddet(a, da):
            return (
                da[:, 0, 0] * a[:, 1, 1]
                + a[:, 0, 0] * da[:, 1, 1]
                - da[:, 0, 1] * a[:, 1, 0]
                - a[:, 0, 1] * da[:, 1, 0]
            )

        return det(z), ddet(z, zs), ddet(z, zu)

    def static_stiffness(self, speed: np.ndarray) -> np.ndarray:
        """``Z(0, U)`` (real), per case."""
        return self.evaluate(np.zeros(len(speed)), speed)[0].real


def state_matrices(cases: list[Case], speeds) -> np.ndarray:
    """``A(U)`` of every ``(case, speed)`` pair, stacked (shape ``(len(cases), n, n)``).

    The operations of :meth:`AeroelasticSystem.state_matrix`, done for all pairs at once: the
    section's loads once per distinct ``(structure, aerodynamics, speed)``, the harvester's
    stacked (:meth:`Harvester.stacked_loads`), one stacked assembly. The matrices are those of
    ``AeroelasticSystem(case).state_matrix(speed)`` bit for bit (a test holds them so), without a
    Python object per pair. All cases must share one state layout.
    """
    layouts = {case.state_labels for case in cases}
    if len(layouts) != 1:
        raise ValueError(f"cases have different state layouts: {sorted(layouts)}")
    # each distinct (structure, aerodynamics) hashed once, then the pairs by (its number, speed)
    uniques, which = distinct(cases)
    section_of = distinct([(c.structure, c.aero) for c in uniques])
    sections_of_cases = [section_of[1][k] for k in which]
    where: dict[tuple, int] = {}
    index = np.array(
        [
            where.setdefault((s, float(u)), len(where))
            for s, u in zip(sections_of_cases, speeds, strict=True)
        ]
    )
    sections = [section_loads(*section_of[0][s], u) for s, u in where]
    loads = {name: np.array([getattr(x, name) for x in sections])[index] for name in _FIELDS}
    harvesters = _harvesters(cases)
    if harvesters:
        part = Harvester.stacked_loads(harvesters)
        m, k = loads["dynamics"].shape[-1], part.dynamics.shape[-1]
        dynamics = np.zeros((len(cases), m + k, m + k))
        dynamics[:, :m, :m] = loads["dynamics"]
        dynamics[:, m:, m:] = part.dynamics
        loads = {  # as aeroharvest.model.system._append, stacked
            "mass": loads["mass"] + part.mass,
            "damping": loads["damping"] + part.damping,
            "stiffness": loads["stiffness"] + part.stiffness,
            "output": np.concatenate([loads["output"], part.output], axis=-1),
            "input_displacement": np.concatenate(
                [loads["input_displacement"], part.input_displacement], axis=-2
            ),
            "input_velocity": np.concatenate(
                [loads["input_velocity"], part.input_velocity], axis=-2
            ),
            "dynamics": dynamics,
        }
    return assemble_state_matrix(LinearLoads(**loads))
