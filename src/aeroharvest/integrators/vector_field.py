"""The one description of a right-hand side: ``f(y) = A y + sum_t g_t phi_t(y[k_t])``.

A linear part (the matrix ``A``) and a list of :class:`Term`\\ s, each a fixed vector ``g_t`` times
a scalar function ``phi_t`` (:mod:`~aeroharvest.integrators.shapes`) of one state ``y[k_t]``. Every
consumer is derived from it, nothing is written twice:

* the compiled kernels (fixed step, adaptive, batch, variational) are generated from it
  (:mod:`~aeroharvest.integrators.codegen`), the shapes' source text pasted in;
* the NumPy right-hand side (:meth:`VectorField.__call__`, the SciPy reference's), the exact
  Jacobian (:meth:`VectorField.jacobian`) and the higher derivatives at a point
  (:meth:`VectorField.derivative`, for normal forms) come from the same shapes.

It knows nothing of aeroelasticity: the model builds it (``AeroelasticSystem.vector_field``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from aeroharvest.integrators.shapes import Shape
from aeroharvest.validation import ParameterError


def signature_of(size: int, terms: Sequence[Term]) -> tuple:
    """What a compiled kernel depends on: the size, and each term's state, kind and parameter
    count (the values are run-time arguments)."""
    return (size, tuple((t.index, t.shape.kind, len(t.shape.parameters())) for t in terms))


def _indices(index) -> tuple[int, ...]:
    return index if isinstance(index, tuple) else (index,)


def _frozen(array, dtype=float) -> np.ndarray:
    out = np.array(array, dtype=dtype)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class Term:
    """``vector * shape(y[index])``: one scalar nonlinearity of one state, spread by a vector.

    ``index`` is a state index, or a tuple of them for a shape of several states
    (``shape.arity``).
    """

    index: int | tuple[int, ...]
    vector: np.ndarray
    shape: Shape

    def __post_init__(self) -> None:
        if not isinstance(self.shape, Shape):
            raise ParameterError(f"Term.shape = {self.shape!r} must be a Shape")
        indices = self.index if isinstance(self.index, tuple | list) else (self.index,)
        for k in indices:
            if isinstance(k, bool) or not isinstance(k, int | np.integer):
                raise ParameterError(f"Term.index = {self.index!r} must be a state index")
        if len(indices) != self.shape.arity:
            raise ParameterError(
                f"Term.index = {self.index!r} names {len(indices)} states, but the shape "
                f"{self.shape.kind} takes {self.shape.arity}"
            )
        index = tuple(int(k) for k in indices)
        object.__setattr__(self, "index", index if self.shape.arity > 1 else index[0])
        object.__setattr__(self, "vector", _frozen(self.vector))

    @property
    def indices(self) -> tuple[int, ...]:
        """The states the shape takes, in order."""
        return _indices(self.index)


@dataclass(frozen=True, eq=False)
class VectorField:
    """``f(y) = A y + sum_t g_t phi_t(y[k_t])`` (see the module docstring).

    Parameters
    ----------
    matrix
        The linear part ``A``, ``(n, n)``.
    terms
        The nonlinear terms; none for a linear system.
    """

    matrix: np.ndarray
    terms: tuple[Term, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        matrix = _frozen(self.matrix)
        if matrix.ndim != 2 or matrix.shape[0] != matrix.shape[1] or matrix.shape[0] == 0:
            raise ParameterError(f"matrix has shape {matrix.shape}: (n, n) with n >= 1 is needed")
        object.__setattr__(self, "matrix", matrix)
        terms = tuple(self.terms)
        n = matrix.shape[0]
        for term in terms:
            if not isinstance(term, Term):
                raise ParameterError(f"terms must be Term objects, not {term!r}")
            if not all(0 <= k < n for k in term.indices):
                raise ParameterError(
                    f"a term acts on state {term.index}: a state index 0..{n - 1} is needed"
                )
            if term.vector.shape != (n,):
                raise ParameterError(
                    f"a term's vector has shape {term.vector.shape}: ({n},) is needed"
                )
        object.__setattr__(self, "terms", terms)

    @property
    def size(self) -> int:
        """Number of states ``n``."""
        return self.matrix.shape[0]

    @property
    def smooth(self) -> bool:
        """Whether every term is smooth (no switches to locate)."""
        return all(term.shape.smooth for term in self.terms)

    @property
    def signature(self) -> tuple:
        """What a compiled kernel depends on: the size, and each term's state and kind.

        The values (``A``, ``g_t`` and the shapes' parameters) are run-time arguments.
        """
        return signature_of(self.size, self.terms)

    def vectors(self) -> np.ndarray:
        """The terms' vectors ``g_t`` as rows, ``(T, n)``."""
        if not self.terms:
            return np.zeros((0, self.size))
        return np.array([t.vector for t in self.terms])

    def parameters(self) -> np.ndarray:
        """The shapes' run-time parameters as rows, ``(T, P)`` (zero-padded)."""
        width = max((len(t.shape.parameters()) for t in self.terms), default=0)
        out = np.zeros((len(self.terms), width))
        for row, term in zip(out, self.terms, strict=True):
            values = term.shape.parameters()
            row[: len(values)] = values
        return out

    def __call__(self, y: np.ndarray) -> np.ndarray:
        """``f(y)``; ``y`` may carry leading axes (``(..., n)``)."""
        y = np.asarray(y, dtype=float)
        out = y @ self.matrix.T
        for term in self.terms:
            value = term.shape.value_of([y[..., k] for k in term.indices])
            out = out + np.multiply.outer(value, term.vector)
        return out

    def jacobian(self, y: np.ndarray) -> np.ndarray:
        """The exact ``df/dy`` at ``y`` (``(..., n, n)`` for ``y`` of shape ``(..., n)``).

        A non-smooth shape gives its one-sided slope (that of the side ``y`` lies on).
        """
        y = np.asarray(y, dtype=float)
        out = np.broadcast_to(self.matrix, y.shape[:-1] + self.matrix.shape).copy()
        for term in self.terms:
            partials = term.shape.partials_of([y[..., k] for k in term.indices])
            for k, slope in zip(term.indices, partials, strict=True):
                out[..., :, k] += np.asarray(slope)[..., None] * term.vector
        return out

    def derivative(self, at: np.ndarray, *directions: ArrayLike) -> np.ndarray:
        """The multilinear form ``D^m f(at)[v_1, ..., v_m]`` for ``m = len(directions) >= 1``.

        ``J(at) v_1`` for ``m = 1``; ``sum_t g_t phi_t^(m)(at[k_t]) prod_i v_i[k_t]`` for
        ``m >= 2`` (the linear part has no higher derivatives). The directions may be complex
        (the critical eigenvectors of a Hopf point).
        """
        if not directions:
            raise ParameterError("derivative needs at least one direction")
        at = np.asarray(at, dtype=float)
        vectors = [np.asarray(v, dtype=complex) for v in directions]
        if len(vectors) == 1:
            return self.jacobian(at) @ vectors[0]
        out = np.zeros(self.size, dtype=complex)
        for term in self.terms:
            ks = term.indices
            value = term.shape.multilinear_of(
                [at[k] for k in ks], [[v[k] for k in ks] for v in vectors]
            )
            out = out + value * term.vector
        return out

    def switches(self) -> tuple[tuple[int, float], ...]:
        """``(state, value)`` of every switching surface ``y[state] = value`` of the terms."""
        return tuple((t.indices[0], s) for t in self.terms for s in t.shape.switches())


@dataclass(frozen=True, eq=False)
class FieldStack:
    """Many vector fields of one signature, stacked (the input of the batch kernels).

    ``matrices`` ``(m, n, n)``, ``vectors`` ``(m, T, n)``, ``parameters`` ``(m, T, P)``; the
    ``template`` gives the terms' states and kinds (its own values are not used).
    """

    matrices: np.ndarray
    vectors: np.ndarray
    parameters: np.ndarray
    template: VectorField

    @classmethod
    def of(cls, fields: Sequence[VectorField]) -> FieldStack:
        """Stack ``fields``; they must share one signature."""
        fields = list(fields)
        if not fields:
            raise ParameterError("no vector fields to stack")
        signatures = {f.signature for f in fields}
        if len(signatures) != 1:
            raise ParameterError(
                f"the vector fields have different signatures (sizes or terms): {sorted(signatures)}"
            )
        return cls(
            matrices=np.array([f.matrix for f in fields]),
            vectors=np.array([f.vectors() for f in fields]),
            parameters=np.array([f.parameters() for f in fields]),
            template=fields[0],
        )

    @classmethod
    def repeat(cls, field_: VectorField, matrices: np.ndarray) -> FieldStack:
        """``field_``'s terms with each of ``matrices`` as the linear part (a speed sweep)."""
        matrices = np.asarray(matrices, dtype=float)
        m = matrices.shape[0]
        return cls(
            matrices=matrices,
            vectors=np.broadcast_to(field_.vectors(), (m,) + field_.vectors().shape),
            parameters=np.broadcast_to(field_.parameters(), (m,) + field_.parameters().shape),
            template=field_,
        )

    def __len__(self) -> int:
        return self.matrices.shape[0]
