"""The second Lyapunov coefficient ``l2`` of a Hopf point: the normal form to fifth order, which
classifies a generalised Hopf (Bautin) point (:func:`second_lyapunov_coefficient`)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from aeroharvest.integrators import VectorField

#: A complex vector (the critical eigenvectors).
ComplexVector = npt.NDArray[np.complexfloating]


def _compositions(exponents: tuple[int, int], parts: int, available):
    """Every ordered tuple of ``parts`` monomials ``(a, b)`` of ``available`` whose exponents add
    up to ``exponents``."""
    if parts == 0:
        if exponents == (0, 0):
            yield ()
        return
    for a, b in available:
        rest = (exponents[0] - a, exponents[1] - b)
        if rest[0] >= 0 and rest[1] >= 0:
            for tail in _compositions(rest, parts - 1, available):
                yield ((a, b), *tail)


def _nonlinear_coefficient(field: VectorField, h: dict, exponents: tuple[int, int]):
    """``R_jk``: ``j! k!`` times the coefficient of ``z^j conj(z)^k`` in the nonlinear part of
    ``f(x)``, ``x = sum h_ab z^a conj(z)^b / (a! b!)`` over the vectors ``h`` known, and the sum
    of the sizes of its contributions (to judge a zero)."""
    from math import factorial

    zero = np.zeros(field.size)
    j, k = exponents
    total = np.zeros(field.size, dtype=complex)
    size = np.zeros(field.size)
    for m in range(2, j + k + 1):
        for parts in _compositions(exponents, m, tuple(h)):
            weight = float(factorial(j) * factorial(k)) / factorial(m)
            for a, b in parts:
                weight /= factorial(a) * factorial(b)
            value = weight * field.derivative(zero, *(h[part] for part in parts))
            total = total + value
            size = size + np.abs(value)
    return total, size


def second_lyapunov_coefficient(
    field: VectorField, frequency: float, q: ComplexVector, p: ComplexVector
) -> tuple[float, float]:
    """Kuznetsov's second Lyapunov coefficient ``l2`` at the equilibrium ``0`` of ``field``, and
    the size of its contributions (to judge a zero).

    The centre manifold ``x = H(z, conj z) = z q + conj(z q) + sum h_jk z^j conj(z)^k/(j! k!)``
    and the normal form ``z' = i omega z + c1 z|z|^2 + c2 z|z|^4`` solve, order by order, the
    homological equations (Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed.,
    Sec. 8.3 and 8.7, with the multilinear forms ``B, C, D, E`` of the field up to fifth order,
    ``R_jk`` the coefficient of ``z^j conj(z)^k`` in ``f(H)`` from the ``h`` found before)::

        h20 = (2 i omega - A)^-1 R20        h11 = -A^-1 R11        c1 = <p, R21> / 2
        h30 = (3 i omega - A)^-1 R30        (i omega - A) h21 = R21 - 2 c1 q,  <p, h21> = 0
        h31 = (2 i omega - A)^-1 (R31 - 6 c1 h20)
        h22 = -A^-1 (R22 - 4 (c1 + conj c1) h11)
        c2 = <p, R32> / 12,     l1 = Re c1 / omega,     l2 = Re c2 / omega

    (``R32`` holds ``E(q, q, q, conj q, conj q)``, ``D(q, q, q, conj h20)``, ...,
    ``B(h11, h21)``: every product of the ``h`` whose exponents add up to ``(3, 2)``.) With ``q``
    scaled as :func:`first_lyapunov_coefficient` scales it, the radial equation is
    ``r' = r (sigma (p - p_H) + omega l1 r^2 + omega l2 r^4)`` in ``z = r e^{i theta}``. At a
    Bautin point (``l1 = 0``) ``l2 < 0`` makes the fold of cycles born there lie where ``l1 > 0``
    (unstable small cycles fold back onto stable large ones); ``l2 > 0`` where ``l1 < 0``.
    """
    a = field.matrix
    n = field.size
    eye = np.eye(n)
    h: dict[tuple[int, int], np.ndarray] = {(1, 0): q, (0, 1): np.conj(q)}

    def add(exponents, vector):
        h[exponents] = vector
        h[exponents[::-1]] = np.conj(vector)

    r20, _ = _nonlinear_coefficient(field, h, (2, 0))
    r11, _ = _nonlinear_coefficient(field, h, (1, 1))
    add((2, 0), np.linalg.solve(2j * frequency * eye - a, r20))
    h[(1, 1)] = -np.linalg.solve(a, r11)
    r21, _ = _nonlinear_coefficient(field, h, (2, 1))
    c1 = np.vdot(p, r21) / 2.0
    r30, _ = _nonlinear_coefficient(field, h, (3, 0))
    add((3, 0), np.linalg.solve(3j * frequency * eye - a, r30))
    # the singular system for h21, bordered by <p, h21> = 0 (its right side is orthogonal to p)
    bordered = np.block([[1j * frequency * eye - a, q[:, None]], [np.conj(p)[None, :], 0.0]])
    solution = np.linalg.solve(bordered, np.concatenate([r21 - 2.0 * c1 * q, [0.0]]))
    add((2, 1), solution[:n])
    r31, _ = _nonlinear_coefficient(field, h, (3, 1))
    add((3, 1), np.linalg.solve(2j * frequency * eye - a, r31 - 6.0 * c1 * h[(2, 0)]))
    r22, _ = _nonlinear_coefficient(field, h, (2, 2))
    h[(2, 2)] = -np.linalg.solve(a, r22 - 4.0 * (c1 + np.conj(c1)) * h[(1, 1)])
    r32, size = _nonlinear_coefficient(field, h, (3, 2))
    c2 = np.vdot(p, r32) / 12.0
    return float(np.real(c2)) / frequency, float(np.abs(np.conj(p)) @ size) / (12.0 * frequency)
