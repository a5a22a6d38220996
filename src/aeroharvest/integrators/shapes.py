"""Scalar nonlinear functions ``phi(x)`` of one state: the building blocks of a vector field's terms.

A :class:`~aeroharvest.integrators.vector_field.VectorField` is ``A y + sum_t g_t phi_t(y[k_t])``.
Each kind of ``phi`` is one class here, and its formula is written once, as source text: the
compiled kernels paste it into their generated code and the NumPy side evaluates the same text
(:meth:`Shape.value`, :meth:`Shape.slope`). Its runtime parameters (a freeplay gap, say) are passed to
the kernels as numbers, so sweeping them compiles nothing new; only ``kind`` is part of a kernel's
identity.

Adding a kind of nonlinearity means adding one class with ``kind``, ``parameters``,
``value_source``, ``slope_source``, ``derivative`` and, if it is not smooth, ``switch_sources`` and
``piece_sources`` (the smooth pieces between the switches, which a step that ends on a switching
surface integrates, so that no stage evaluates the other side's piece). Most shapes take one
state; a shape of several states (:class:`Monomial`, for polynomial vector fields such as normal
forms) sets ``arity`` and overrides the ``*_of`` methods, which take one name or value per state.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from aeroharvest.validation import ParameterError, check_range, check_real


@functools.lru_cache(maxsize=256)
def _compiled(expression: str, parameter_count: int):
    """The source ``expression`` of ``x`` and ``p0..`` as a NumPy function ``(x, p) -> array``."""
    names = ", ".join(["x"] + [f"p{i}" for i in range(parameter_count)])
    code = eval(f"lambda {names}: {expression}", {"np": np})  # noqa: S307 - our own source text

    def evaluate(x, parameters):
        return np.asarray(code(np.asarray(x, dtype=float), *parameters), dtype=float)

    return evaluate


class Shape:
    """Interface of a scalar nonlinearity ``phi(x)`` (see the module docstring)."""

    #: Identity in generated kernels (with the parameter count): one compiled kernel per kind.
    kind: str = ""
    #: Whether ``phi`` is infinitely differentiable everywhere.
    smooth: bool = True
    #: How many states ``phi`` takes.
    arity: int = 1

    def parameters(self) -> tuple[float, ...]:
        """Runtime parameters, in the order the sources name them ``p[0], p[1], ...``."""
        return ()

    def value_source(self, x: str, p: Sequence[str]) -> str:
        """Source of ``phi(x)`` (valid NumPy and Numba) with the parameters named ``p``."""
        raise NotImplementedError

    def slope_source(self, x: str, p: Sequence[str]) -> str:
        """Source of ``phi'(x)``."""
        raise NotImplementedError

    def switch_sources(self, p: Sequence[str]) -> tuple[str, ...]:
        """Sources of the values of ``x`` where ``phi`` is not smooth (none for a smooth shape),
        in increasing order."""
        return ()

    def piece_sources(self, x: str, p: Sequence[str]) -> tuple[str, ...]:
        """Sources of the smooth pieces of ``phi``, one more than there are switches: piece ``m``
        is ``phi`` between switches ``m - 1`` and ``m``, continued smoothly beyond them (a smooth
        shape is its own single piece)."""
        return (self.value_source(x, p),)

    def derivative(self, x: np.ndarray | float, order: int) -> np.ndarray:
        """``d^order phi / dx^order`` at ``x`` (order 0 is the value)."""
        raise NotImplementedError

    # Derived from the sources: the formula exists once.
    def _evaluate(self, source: str, x) -> np.ndarray:
        p = self.parameters()
        return _compiled(source, len(p))(x, p)

    def value(self, x: np.ndarray | float) -> np.ndarray:
        """``phi(x)``, elementwise, from :meth:`value_source`."""
        names = [f"p{i}" for i in range(len(self.parameters()))]
        return self._evaluate(self.value_source("x", names), x)

    def slope(self, x: np.ndarray | float) -> np.ndarray:
        """``phi'(x)``, elementwise, from :meth:`slope_source`."""
        names = [f"p{i}" for i in range(len(self.parameters()))]
        return self._evaluate(self.slope_source("x", names), x)

    # The interface for any arity: one name or value per state. A shape of one state gets these
    # from the methods above; a shape of several states overrides them.
    def value_source_of(self, xs: Sequence[str], p: Sequence[str]) -> str:
        """Source of ``phi(x_1, ..., x_arity)``."""
        return self.value_source(xs[0], p)

    def partial_sources_of(self, xs: Sequence[str], p: Sequence[str]) -> list[str]:
        """Sources of the partial derivatives ``d phi / d x_j``."""
        return [self.slope_source(xs[0], p)]

    def value_of(self, xs: Sequence[np.ndarray]) -> np.ndarray:
        """``phi`` at the states ``xs`` (one array per state)."""
        return self.value(xs[0])

    def partials_of(self, xs: Sequence[np.ndarray]) -> list[np.ndarray]:
        """The partial derivatives at ``xs``."""
        return [self.slope(xs[0])]

    def multilinear_of(
        self, at: Sequence[float], directions: Sequence[Sequence[complex]]
    ) -> complex:
        """``D^m phi(at)[d_1, ..., d_m]``, each direction one component per state."""
        product = np.prod([d[0] for d in directions])
        return complex(complex(self.derivative(at[0], len(directions))) * product)

    def switches(self) -> tuple[float, ...]:
        """Values of ``x`` where ``phi`` is not smooth, from :meth:`switch_sources`."""
        p = self.parameters()
        names = [f"p{i}" for i in range(len(p))]
        return tuple(float(_compiled(s, len(p))(0.0, p)) for s in self.switch_sources(names))


@dataclass(frozen=True)
class Power(Shape):
    """``phi(x) = x^exponent`` for a whole ``exponent >= 2`` (quadratic, cubic, quintic springs).

    The power is written as repeated products (``x * x * x``), as a kernel would compute it.
    """

    exponent: int

    def __post_init__(self) -> None:
        if isinstance(self.exponent, bool) or not isinstance(self.exponent, int | np.integer):
            raise ParameterError(f"Power.exponent = {self.exponent!r} must be a whole number")
        if self.exponent < 2:
            raise ParameterError(
                f"Power.exponent = {self.exponent!r} is out of range: allowed is >= 2 "
                "(the linear part belongs to the matrix)"
            )

    @property
    def kind(self) -> str:  # type: ignore[override]
        return f"power{int(self.exponent)}"

    def value_source(self, x: str, p: Sequence[str]) -> str:
        return " * ".join([x] * int(self.exponent))

    def slope_source(self, x: str, p: Sequence[str]) -> str:
        e = int(self.exponent)
        if e == 2:
            return f"2.0 * {x}"
        return f"{float(e)!r} * ({' * '.join([x] * (e - 1))})"

    def derivative(self, x, order: int) -> np.ndarray:
        e = int(self.exponent)
        x = np.asarray(x, dtype=float)
        if order == 0:
            return self.value(x)
        if order == 1:
            return self.slope(x)
        if order > e:
            return np.zeros_like(x)
        factor = math.factorial(e) / math.factorial(e - order)
        return factor * x ** (e - order)


@dataclass(frozen=True)
class Freeplay(Shape):
    """The change that freeplay makes to a linear restoring term: ``phi(x) = r(x) - x``.

    With half-gap ``gap > 0`` and preload offset ``preload`` the restoring term ``x`` becomes
    ``r(x) = u - clip(u, -gap, gap)`` with ``u = x - preload``: zero in the gap
    ``|x - preload| <= gap``, ``x - preload - gap`` above it and ``x - preload + gap`` below. So
    ``phi(x) = -(preload + clip(x - preload, -gap, gap))``: bounded, continuous, piecewise linear,
    with switches at ``x = preload - gap`` and ``x = preload + gap``.
    """

    gap: float
    preload: float = 0.0

    kind = "freeplay"
    smooth = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "gap", check_range("freeplay gap", self.gap, above=0.0))
        object.__setattr__(self, "preload", check_real("freeplay preload", self.preload))

    def parameters(self) -> tuple[float, ...]:
        return (self.preload, self.gap)

    def value_source(self, x: str, p: Sequence[str]) -> str:
        return f"-({p[0]} + np.minimum(np.maximum({x} - {p[0]}, -{p[1]}), {p[1]}))"

    def slope_source(self, x: str, p: Sequence[str]) -> str:
        # -1 strictly inside the gap, 0 outside
        return f"(-1.0 * (np.abs({x} - {p[0]}) < {p[1]}))"

    def switch_sources(self, p: Sequence[str]) -> tuple[str, ...]:
        return (f"({p[0]} - {p[1]})", f"({p[0]} + {p[1]})")

    def piece_sources(self, x: str, p: Sequence[str]) -> tuple[str, ...]:
        # below the gap, in it, above it
        return (f"(-({p[0]} - {p[1]}))", f"(-{x})", f"(-({p[0]} + {p[1]}))")

    def derivative(self, x, order: int) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if order == 0:
            return self.value(x)
        if order == 1:
            return np.where(np.abs(x - self.preload) < self.gap, -1.0, 0.0)
        # Zero away from the switches; not defined on them.
        on_switch = np.isclose(np.abs(x - self.preload), self.gap, rtol=0.0, atol=1e-300)
        return np.where(on_switch, np.nan, 0.0)


@dataclass(frozen=True)
class Monomial(Shape):
    """``phi(x_1, ..., x_m) = prod_j x_j^{e_j}`` of several states, total degree >= 2.

    The terms of a polynomial vector field (a normal form, say): ``x y^2`` is
    ``Monomial((1, 2))`` on the states ``(x, y)``.
    """

    exponents: tuple[int, ...]

    def __post_init__(self) -> None:
        exponents = tuple(self.exponents)
        if not exponents or any(
            isinstance(e, bool) or not isinstance(e, int | np.integer) or e < 0 for e in exponents
        ):
            raise ParameterError(
                f"Monomial.exponents = {self.exponents!r} must be whole numbers >= 0"
            )
        if sum(exponents) < 2:
            raise ParameterError(
                f"Monomial.exponents = {self.exponents!r}: the degree must be >= 2 (the linear "
                "part belongs to the matrix)"
            )
        object.__setattr__(self, "exponents", tuple(int(e) for e in exponents))

    @property
    def arity(self) -> int:  # type: ignore[override]
        return len(self.exponents)

    @property
    def kind(self) -> str:  # type: ignore[override]
        return "monomial" + "_".join(str(e) for e in self.exponents)

    @staticmethod
    def _product(xs: Sequence[str], exponents: Sequence[int]) -> str:
        factors = [x for x, e in zip(xs, exponents, strict=True) for _ in range(e)]
        return " * ".join(factors) if factors else "1.0"

    def value_source_of(self, xs: Sequence[str], p: Sequence[str]) -> str:
        return self._product(xs, self.exponents)

    def partial_sources_of(self, xs: Sequence[str], p: Sequence[str]) -> list[str]:
        out = []
        for j, e in enumerate(self.exponents):
            if e == 0:
                out.append("0.0")
                continue
            lowered = list(self.exponents)
            lowered[j] -= 1
            out.append(f"{float(e)!r} * ({self._product(xs, lowered)})")
        return out

    def value_of(self, xs):
        names = [f"x{j}" for j in range(self.arity)]
        return _compiled_many(self.value_source_of(names, ()), self.arity)(xs)

    def partials_of(self, xs):
        names = [f"x{j}" for j in range(self.arity)]
        return [_compiled_many(s, self.arity)(xs) for s in self.partial_sources_of(names, ())]

    def multilinear_of(self, at, directions) -> complex:
        """Sum over every assignment of the directions to the states of the mixed partial."""
        import itertools

        m = len(directions)
        total = 0j
        for assignment in itertools.product(range(self.arity), repeat=m):
            orders = [assignment.count(j) for j in range(self.arity)]
            coefficient = 1.0
            for x, e, k in zip(at, self.exponents, orders, strict=True):
                if k > e:
                    coefficient = 0.0
                    break
                coefficient *= math.factorial(e) / math.factorial(e - k) * float(x) ** (e - k)
            if coefficient:
                total += coefficient * np.prod(
                    [d[j] for d, j in zip(directions, assignment, strict=True)]
                )
        return complex(total)

    def value_source(self, x: str, p: Sequence[str]) -> str:
        return self.value_source_of([x], p)

    def slope_source(self, x: str, p: Sequence[str]) -> str:
        return self.partial_sources_of([x], p)[0]

    def derivative(self, x, order: int) -> np.ndarray:
        raise ParameterError("a Monomial of several states has no one-state derivative")


@functools.lru_cache(maxsize=256)
def _compiled_many(expression: str, arity: int):
    names = ", ".join(f"x{j}" for j in range(arity))
    code = eval(f"lambda {names}: {expression}", {"np": np})  # noqa: S307 - our own source text

    def evaluate(xs):
        arrays = [np.asarray(x, dtype=float) for x in xs]
        return np.asarray(code(*arrays), dtype=float) * np.ones(np.broadcast(*arrays).shape)

    return evaluate
