"""Bautin (generalised Hopf) points: the second Lyapunov coefficient against closed forms, the
points on grid values, and no Bautin point where a pure cubic vanishes (issue 18, item 4)."""

import itertools

import numpy as np
import pytest

import aeroharvest as ah
from aeroharvest.analysis.bifurcation.hopf import (
    critical_eigenvectors,
    first_lyapunov_coefficient,
    second_lyapunov_coefficient,
)
from aeroharvest.casefile import with_overrides
from aeroharvest.integrators import Term, VectorField
from aeroharvest.integrators.shapes import Monomial

DEGREE = 5  # l2 needs the field to fifth order

# --- polynomials in n variables as {exponents: coefficient}, truncated at DEGREE ---------------


def _mul(p, q):
    out = {}
    for (ea, ca), (eb, cb) in itertools.product(p.items(), q.items()):
        e = tuple(x + y for x, y in zip(ea, eb, strict=True))
        if sum(e) <= DEGREE:
            out[e] = out.get(e, 0.0) + ca * cb
    return out


def _add(*polys):
    out = {}
    for p in polys:
        for e, c in p.items():
            out[e] = out.get(e, 0.0) + c
    return out


def _scale(p, c):
    return {e: c * v for e, v in p.items()}


def _compose(p, inner):
    """``p(inner_1(x), ..., inner_n(x))``."""
    n = len(inner)
    out = {}
    for e, c in p.items():
        term = {(0,) * n: c}
        for k, power in enumerate(e):
            for _ in range(power):
                term = _mul(term, inner[k])
        out = _add(out, term)
    return out


def _partial(p, k):
    out = {}
    for e, c in p.items():
        if e[k]:
            d = list(e)
            d[k] -= 1
            out[tuple(d)] = out.get(tuple(d), 0.0) + c * e[k]
    return out


def _conjugate(field, forward, inverse):
    """``x' = DPhi(y) f(y)`` at ``y = Phi^-1(x)``: the field in the coordinates ``x = Phi(y)``."""
    n = len(field)
    at = [inverse[k] for k in range(n)]
    f_at = [_compose(f, at) for f in field]
    return [
        _add(*(_mul(_compose(_partial(forward[i], j), at), f_at[j]) for j in range(n)))
        for i in range(n)
    ]


def _monomial(n, *pairs, c=1.0):
    e = [0] * n
    for k, power in pairs:
        e[k] += power
    return {tuple(e): c}


def _vector_field(polys):
    """The polynomial field as a VectorField: its linear part and monomial terms."""
    n = len(polys)
    matrix = np.zeros((n, n))
    terms = {}
    for i, p in enumerate(polys):
        for e, c in p.items():
            if abs(c) < 1e-300:
                continue
            if sum(e) == 1:
                matrix[i, e.index(1)] += c
            elif sum(e) > 1:
                terms.setdefault(e, np.zeros(n))[i] += c
    return VectorField(
        matrix=matrix,
        terms=tuple(
            Term(index=tuple(range(n)), vector=v, shape=Monomial(e)) for e, v in terms.items()
        ),
    )


def _normal_form(n, l1, l2):
    """z' = i z + l1 z|z|^2 + l2 z|z|^4 in x = Re z, y = Im z; further states decay: y_k' = -y_k."""

    def m(*pairs, c=1.0):
        return _monomial(n, *pairs, c=c)

    radius2 = _add(m((0, 2)), m((1, 2)))
    radius4 = _mul(radius2, radius2)
    grow = _add(_scale(radius2, l1), _scale(radius4, l2))
    x, y = m((0, 1)), m((1, 1))
    field = [_add(_scale(y, -1.0), _mul(x, grow)), _add(x, _mul(y, grow))]
    field += [_scale(m((k, 1)), -1.0) for k in range(2, n)]
    return field


def _coefficients(field):
    q, p = critical_eigenvectors(field.matrix, 1.0, normalise=0)
    return first_lyapunov_coefficient(field, 1.0, q, p)[0], second_lyapunov_coefficient(
        field, 1.0, q, p
    )


@pytest.mark.parametrize(("l1", "l2"), [(0.0, -1.0), (1.0, -1.0), (-0.5, 2.0)])
def test_l2_of_the_bautin_normal_form_is_its_fifth_order_coefficient(l1, l2):
    """x = 2 Re(w) for q_x = 1: w = z / 2, so the coefficients are 4 l1 and 16 l2."""
    found_l1, (found_l2, size) = _coefficients(_vector_field(_normal_form(2, l1, l2)))
    assert found_l1 == pytest.approx(4 * l1, abs=1e-13)
    assert found_l2 == pytest.approx(16 * l2, rel=1e-13) and size > 0


@pytest.mark.parametrize("n", [2, 3])
def test_l2_is_the_same_in_curved_coordinates_with_quadratic_and_cubic_terms(n):
    """A polynomial change of coordinates with the identity as its linear part (two triangular
    maps, whose inverses are polynomials) leaves l1 and l2 unchanged, but fills the field with
    quadratic, cubic and quartic terms: every h_jk and every multilinear form of l2 is used, and
    with a third, decaying state the centre manifold is curved out of the plane."""
    field = _normal_form(n, 0.3, -0.7)

    def m(*pairs, c=1.0):
        return _monomial(n, *pairs, c=c)

    x = [m((k, 1)) for k in range(n)]
    # Phi: y2 += 0.8 y1^2 - 0.5 y1^3 (and y3 += 0.6 y1 y2 + 0.4 y2^2)
    forward = [x[0], _add(x[1], m((0, 2), c=0.8), m((0, 3), c=-0.5))]
    inverse = [x[0], _add(x[1], m((0, 2), c=-0.8), m((0, 3), c=0.5))]
    if n == 3:
        forward.append(_add(x[2], m((0, 1), (1, 1), c=0.6), m((1, 2), c=0.4)))
        inverse.append(
            _add(
                x[2],
                _scale(
                    _compose(_add(m((0, 1), (1, 1), c=0.6), m((1, 2), c=0.4)), [*inverse, x[2]]),
                    -1.0,
                ),
            )
        )
    field = _conjugate(field, forward, inverse)
    # Psi: y1 += -0.9 y2^2 (+ 0.3 y2 y3): triangular the other way
    shift = _add(m((1, 2), c=-0.9), m((1, 1), (n - 1, 1), c=0.3) if n == 3 else {})
    forward = [_add(x[0], shift), *x[1:]]
    inverse = [_add(x[0], _scale(shift, -1.0)), *x[1:]]
    field = _vector_field(_conjugate(field, forward, inverse))
    assert any(sum(t.shape.exponents) == 2 for t in field.terms)  # quadratic terms now
    found_l1, (found_l2, _) = _coefficients(field)
    assert found_l1 == pytest.approx(4 * 0.3, rel=1e-11)
    assert found_l2 == pytest.approx(16 * -0.7, rel=1e-10)


# --- Bautin points on the boundary -----------------------------------------------------------

LPW = "lee-price-wong-1999"


@pytest.mark.parametrize(
    ("case", "key", "values"),
    [
        (LPW, "stiffness.pitch.cubic", [-3.0, -1.0, 1.0, 3.0]),
        (LPW, "stiffness.pitch.cubic", [-3.0, 0.0, 3.0]),
        ("seed-quasi-steady", "structure.delta", [-5.0, 5.0]),
    ],
)
def test_a_pure_cubic_through_zero_is_no_bautin_point(case, key, values):
    """l1 is odd in a lone cubic coefficient: it changes sign at 0, where the section is linear
    (no cycles branch off there), not at a Bautin point."""
    boundary = ah.hopf_boundary(case, key, values)
    assert boundary.bautin == ()
    assert f"l1 changes sign at {key} = 0, where the section is linear" in boundary.message
    assert boundary.status == "traced"


def test_a_bautin_point_on_a_grid_value_is_found_and_classified_by_l2():
    """With a quintic beside the cubic, l1 (linear in the cubic) vanishes at cubic = 0, a
    grid value: found there (missed before: l1 a * l1 b = 0 on both sides), with the same l2 as
    the point located between grid values, negative (a hardening quintic: the fold of cycles
    born there lies on the subcritical side, unstable small cycles folding onto stable large
    ones)."""
    case = with_overrides(ah.load_case(LPW), ["stiffness.pitch.quintic=10"])
    on_grid = ah.hopf_boundary(case, "stiffness.pitch.cubic", [-1.0, 0.0, 1.0])
    between = ah.hopf_boundary(case, "stiffness.pitch.cubic", [-1.0, 0.5, 1.0])
    (point,) = on_grid.bautin
    assert point.value == 0.0 and point.hopf.criticality == "degenerate"
    assert "Bautin" in point.hopf.message and "linear" not in point.hopf.message
    (located,) = between.bautin
    assert abs(located.value) < 1e-9
    assert point.second_lyapunov_coefficient < 0 and point.bautin_type == "subcritical-fold"
    assert located.second_lyapunov_coefficient == pytest.approx(
        point.second_lyapunov_coefficient, rel=1e-6
    )
    data = on_grid.to_dict()["bautin"][0]
    assert data["second_lyapunov_coefficient"] == point.second_lyapunov_coefficient
    assert data["bautin_type"] == "subcritical-fold"


def test_l2_scales_with_the_quintic_alone_at_the_bautin_point():
    """At cubic = 0 the quintic is the only nonlinear term: l2 is linear in its coefficient
    (no quadratic or cubic term feeds the h_jk), negative for a hardening quintic."""
    values = []
    for quintic in (5.0, 10.0, -10.0):
        case = with_overrides(ah.load_case(LPW), [f"stiffness.pitch.quintic={quintic}"])
        (point,) = ah.hopf_boundary(case, "stiffness.pitch.cubic", [-1.0, 0.0, 1.0]).bautin
        values.append(point.second_lyapunov_coefficient)
    assert values[1] == pytest.approx(2 * values[0], rel=1e-9)
    assert values[2] == pytest.approx(-values[1], rel=1e-9)
    assert values[1] < 0
