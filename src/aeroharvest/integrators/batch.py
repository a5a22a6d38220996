"""Many trajectories at once: a fixed-step method on a stack of vector fields, reductions only, and
an adaptive high-order method (Tsit5, DOP853) to a common end time.

Parameter sweeps (a grid of coupling, load resistance and speed) integrate thousands of small
systems that share a vector field's signature and differ in its values. Stepping them one by one
pays the per-step overhead of a small system thousands of times; here they advance together in a
structure-of-arrays layout (``state[i, trajectory]``) in a kernel generated for the signature
(:func:`aeroharvest.integrators.codegen.batch_source`): the loop over trajectories is innermost,
each trajectory's step in scalars, and blocks of trajectories are spread over the cores with
``prange``.

Nothing but reductions is kept: the final state, and over the last ``window`` steps the largest
``|y_i|`` and the time mean of ``y_i^2``. The latter gives the mean powers of Eq. (4) without storing
a time history, e.g. ``P_h = zeta_h <h_dot^2>``, ``P_alpha = zeta_alpha <alpha_dot^2>`` (with the
case's scaling) and ``P_e = <v^2> / lambda``.

Optionally the peaks (local maxima) of one state are tracked over the whole run, again without a
history: each step's interval ``[t_j, t_{j+1}]`` is searched exactly as
:func:`aeroharvest.analysis.time.peaks.peaks` searches it (the slope ``f(y)_signal`` falls from > 0 to
<= 0; time and value from the cubic Hermite interpolant), and the number of peaks and the last two
of them are kept. That is what comparing successive peak amplitudes (the nonlinear flutter search)
needs.

:func:`integrate_batch_adaptive` runs Tsit5 or DOP853 on every trajectory with its own step size
(:func:`aeroharvest.integrators.codegen.adaptive_batch_source`) and keeps the end states: what the
finite differences of shooting (``n + 1`` neighbouring runs) or a continuation's predictor need.

Each trajectory of a batch reproduces the single-trajectory run of
:func:`aeroharvest.integrators.integrate` with the same method bit for bit.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from time import perf_counter

import numpy as np

from aeroharvest.integrators import codegen
from aeroharvest.integrators.driver import MAX_TIME
from aeroharvest.integrators.kernels import STATUS_MESSAGES, SUCCESS
from aeroharvest.integrators.settings import IntegratorSettings, given
from aeroharvest.integrators.step_stability import check_fixed_step
from aeroharvest.integrators.tableaus import RK4, TABLEAUS
from aeroharvest.integrators.vector_field import FieldStack, VectorField
from aeroharvest.processes import python_handlers_deferred
from aeroharvest.validation import ParameterError, check_bool, check_range

#: Trajectories per block: a block's work arrays (a few ``n * BLOCK`` doubles) stay in L1.
BLOCK = 64
#: How long one call of the batch kernel runs, in seconds: a long batch is made in calls of about
#: this (:func:`next_call_steps`), so that SIGINT or SIGTERM stops it within about that. Calls much
#: shorter cost time: the threads of the parallel kernel wait actively (spin) around each call.
CALL_SECONDS = 0.25
#: The work of the first call, in lane-steps times states squared (the cost of a step of ``A y``):
#: a few hundredths of a second on one core of this project's machines (:func:`first_call_steps`).
CALL_WORK = 2**25


def first_call_steps(m: int, n: int) -> int:
    """The steps of the first call of the batch kernel for ``m`` trajectories of ``n`` states:
    as many as make :data:`CALL_WORK`, lanes counted by the groups of
    :data:`~aeroharvest.integrators.codegen.BATCH_LANES` that run together.

    Examples
    --------
    >>> first_call_steps(16, 5) == CALL_WORK // (16 * 25)
    True
    """
    lanes = -(-m // codegen.BATCH_LANES) * codegen.BATCH_LANES
    return max(1, CALL_WORK // (lanes * n * n))


def next_call_steps(steps: int, seconds: float) -> int:
    """The steps of the next call, for about :data:`CALL_SECONDS`, after a call of ``steps``
    steps that took ``seconds`` (at most 8 times as many, at least half as many). Where the calls
    begin and end changes no bit of the results (the run is carried from call to call as is).

    Examples
    --------
    >>> next_call_steps(1000, CALL_SECONDS / 2), next_call_steps(1000, 60.0)
    (2000, 500)
    """
    ratio = CALL_SECONDS / max(seconds, 1e-9)
    return max(1, int(steps * min(8.0, max(0.5, ratio))))


@dataclass(frozen=True, kw_only=True, eq=False)
class BatchResult:
    """Reductions of a batch of fixed-step runs; rows are trajectories, columns states.

    ``final_state`` is the state at the end (or where a run stopped); ``max_abs`` and
    ``mean_square`` are ``max |y_i|`` and the time mean of ``y_i^2`` over the states after the last
    ``window`` steps (nan for a run that stopped). ``status`` holds the codes of
    :mod:`aeroharvest.integrators.kernels` (0 completed, 1 non-finite, 2 past the bound) and
    ``steps`` the steps completed.

    With a ``signal`` state (``integrate_batch(..., signal=i)``), its peaks over the whole run (up
    to where a run stopped), as :func:`aeroharvest.analysis.time.peaks.peaks` finds them on the full
    history: ``peak_count`` how many, ``last_peak`` / ``last_peak_time`` the value and time of the
    last and ``previous_peak`` / ``previous_peak_time`` of the one before (nan where there are
    fewer). Without a signal these are None.
    """

    final_state: np.ndarray
    max_abs: np.ndarray
    mean_square: np.ndarray
    status: np.ndarray
    steps: np.ndarray
    dt: float
    n_steps: int
    window: int
    signal: int | None = None
    peak_count: np.ndarray | None = None
    last_peak: np.ndarray | None = None
    last_peak_time: np.ndarray | None = None
    previous_peak: np.ndarray | None = None
    previous_peak_time: np.ndarray | None = None

    @property
    def success(self) -> np.ndarray:
        """Which runs completed all their steps."""
        return self.status == SUCCESS

    def messages(self) -> list[str]:
        """What each status means, per trajectory."""
        return [STATUS_MESSAGES[int(code)] for code in self.status]


def _lanes_last(name: str, array: np.ndarray, m: int, shape: tuple[int, ...]) -> np.ndarray:
    """``array`` of shape ``shape`` (one for all) or ``(m,) + shape`` as lanes-last, contiguous."""
    values = np.asarray(array, dtype=float)
    if values.shape == shape:
        values = np.broadcast_to(values, (m,) + shape)
    if values.shape != (m,) + shape:
        raise ParameterError(
            f"{name} has shape {values.shape}: {shape} or {(m,) + shape} is needed for {m} "
            "trajectories"
        )
    return np.ascontiguousarray(np.moveaxis(values, 0, -1))


@dataclass(frozen=True, kw_only=True, eq=False)
class AdaptiveBatchResult:
    """End states of a batch of adaptive runs; rows are trajectories.

    ``final_state`` is the state at ``t_end`` (or where a run stopped, at ``time``); ``status``
    holds the codes of :mod:`aeroharvest.integrators.kernels`, ``steps`` and ``rejected_steps``
    the accepted and rejected steps of each run, as :func:`aeroharvest.integrators.integrate`
    reports them for the same run.
    """

    final_state: np.ndarray
    time: np.ndarray
    status: np.ndarray
    steps: np.ndarray
    rejected_steps: np.ndarray
    t_end: float
    settings: IntegratorSettings

    @property
    def success(self) -> np.ndarray:
        """Which runs reached ``t_end``."""
        return self.status == SUCCESS

    def messages(self) -> list[str]:
        """What each status means, per trajectory."""
        return [STATUS_MESSAGES[int(code)] for code in self.status]


def _stack(fields, y0s) -> tuple[FieldStack, np.ndarray, int]:
    """The fields as a stack of ``m`` (one field broadcast over ``m`` initial states)."""
    if isinstance(fields, VectorField):
        fields = [fields]
    stack = fields if isinstance(fields, FieldStack) else FieldStack.of(fields)
    n = stack.template.size
    y0_values = np.asarray(y0s, dtype=float)
    m = len(stack)
    if m == 1 and y0_values.ndim == 2:
        m = y0_values.shape[0]
        stack = FieldStack(
            matrices=np.broadcast_to(stack.matrices, (m, n, n)),
            vectors=np.broadcast_to(stack.vectors, (m,) + stack.vectors.shape[1:]),
            parameters=np.broadcast_to(stack.parameters, (m,) + stack.parameters.shape[1:]),
            template=stack.template,
        )
    return stack, y0_values, m


def integrate_batch_adaptive(
    fields: FieldStack | Sequence[VectorField] | VectorField,
    y0s: np.ndarray,
    *,
    t_end: float,
    settings: IntegratorSettings | None = None,
    bound: float | np.ndarray | None = None,
    block: int = BLOCK,
    **options,
) -> AdaptiveBatchResult:
    """Integrate many trajectories ``y' = f_t(y)`` from ``t = 0`` to ``t_end`` at once with an
    adaptive high-order method, each with its own steps.

    Runs compiled on all of Numba's threads. Every trajectory takes exactly the steps of
    :func:`aeroharvest.integrators.integrate` with the same settings (the same bits); lanes that
    finish or stop early are masked while the others go on.

    Parameters
    ----------
    fields
        The vector fields, one per trajectory, of one signature (as for :func:`integrate_batch`).
    y0s
        Initial states, ``(m, n)``, or one ``(n,)`` for all.
    t_end
        End time (> 0).
    settings
        ``method="tsit5"`` or ``"dop853"`` (default) and its tolerances, step limits and
        ``max_steps`` (:class:`~aeroharvest.integrators.settings.IntegratorSettings`), or give them
        as keyword ``options``.
    bound
        Largest allowed ``|y_i|`` (scalar or per state); None for no bound.
    block
        Trajectories per work item of the threads.

    Returns
    -------
    AdaptiveBatchResult
        End states, times, statuses and step counts.
    """
    if settings is not None and options:
        raise ParameterError("give the integrator options as settings or as keywords, not both")
    if settings is None:
        settings = IntegratorSettings.from_options(IntegratorSettings(method="dop853"), **options)
    tableau = TABLEAUS.get(settings.method)
    if tableau is None or tableau.control is None:
        raise ParameterError(
            f"method = {settings.method!r} has no adaptive batch kernel; use 'tsit5' or 'dop853'"
        )
    t_end = check_range("t_end", t_end, above=0.0, at_most=MAX_TIME)
    check_range("block", block, at_least=1)
    stack, y0_values, m = _stack(fields, y0s)
    n = stack.template.size
    bounds = np.full(n, np.inf) if bound is None else np.asarray(bound, dtype=float)
    bounds = np.broadcast_to(bounds, (n,)).copy()
    if np.any(~(bounds > 0)):
        raise ParameterError(f"bound = {bound!r} is out of range: allowed is > 0")
    first = settings.first_step if settings.first_step is not None else min(1e-2, t_end)
    largest = float(settings.max_step if settings.max_step is not None else np.inf)
    kernel = codegen.adaptive_batch_kernel(tableau, stack.template, fma=settings.fma)
    with python_handlers_deferred():  # a handler that raises as the kernel returns: a crash
        final, time, status, steps, rejected = kernel(
            _lanes_last("matrices", stack.matrices, m, (n, n)),
            _lanes_last("vectors", stack.vectors, m, stack.vectors.shape[1:]),
            _lanes_last("parameters", stack.parameters, m, stack.parameters.shape[1:]),
            _lanes_last("y0s", y0_values, m, (n,)),
            float(t_end),
            float(given(settings.rtol, "rtol")),
            float(given(settings.atol, "atol")),
            float(first),
            largest,
            int(given(settings.max_steps, "max_steps")),
            bounds,
            int(block),
        )
    return AdaptiveBatchResult(
        final_state=final.T.copy(),
        time=time,
        status=status,
        steps=steps,
        rejected_steps=rejected,
        t_end=float(t_end),
        settings=settings,
    )


def integrate_batch(
    fields: FieldStack | Sequence[VectorField] | VectorField,
    y0s: np.ndarray,
    *,
    dt: float,
    n_steps: int,
    window: int,
    bound: float | np.ndarray | None = None,
    block: int = BLOCK,
    signal: int | None = None,
    fma: bool = False,
) -> BatchResult:
    """Integrate many trajectories ``y' = f_t(y)`` at once with RK4 (fixed step).

    Runs compiled on all of Numba's threads (set their number with ``numba.set_num_threads``).
    Each trajectory takes ``n_steps`` steps of size ``dt`` from ``t = 0`` and stops early, with a
    status, if its state becomes non-finite or passes ``bound``. No time history is stored.

    Parameters
    ----------
    fields
        The vector fields, one per trajectory, all of one signature: a
        :class:`~aeroharvest.integrators.vector_field.FieldStack` (as
        :meth:`AeroelasticSystem.vector_fields` stacks them over speeds), a sequence of
        :class:`~aeroharvest.integrators.vector_field.VectorField`, or one field for all.
    y0s
        Initial states, shape ``(m, n)``, or one of shape ``(n,)`` for all.
    dt, n_steps
        Step and number of steps (the runs end at ``t = n_steps * dt``).
    window
        Number of final steps (``1 <= window <= n_steps``) over which ``max |y_i|`` and the mean of
        ``y_i^2`` are taken: the mean is ``sum(y_i(t_s)^2) / window`` over the states after steps
        ``s = n_steps - window + 1, ..., n_steps``. Mean powers follow without a time history, e.g.
        ``P_e = mean_square[:, v] / lam`` and ``P_h = zeta_h * mean_square[:, h_dot]`` in the
        case's scaling.
    bound
        Largest allowed ``|y_i|`` (scalar or per state); None for no bound.
    block
        Trajectories advanced together per work item.
    signal
        State index (``0 <= signal < n``) whose peaks (local maxima) are tracked over the whole
        run, or None for none. Every step interval ``[t_j, t_j + dt]`` where the slope
        ``f(y)_signal`` falls from > 0 to <= 0 holds a peak, with time and value from the cubic
        Hermite interpolant there, exactly as :func:`aeroharvest.analysis.time.peaks.peaks` finds them
        on the full history ``(t, y[:, signal], f(y)[:, signal])``. A run that stops early keeps
        the peaks found up to (and in) the step where it stopped.
    fma
        Let the kernel fuse multiplies and adds into FMA instructions (about 1.2x faster; the
        results differ in the last bits from the strict kernel's and from single runs', see
        :class:`~aeroharvest.integrators.settings.IntegratorSettings`).

    Returns
    -------
    BatchResult
        Final states and windowed reductions per trajectory, with status codes; with a signal,
        also ``peak_count``, ``last_peak``, ``last_peak_time``, ``previous_peak`` and
        ``previous_peak_time`` (nan where fewer peaks were found).

    Notes
    -----
    A long batch is made in calls of the kernel of about :data:`CALL_SECONDS` each, every run
    carried from one call to the next as it is (the same bits, however it is divided). SIGINT and
    SIGTERM wait for the end of the call: their Python handlers (``KeyboardInterrupt``, a sweep's
    stop) run between two calls, never inside the compiled code nor as it returns.

    Examples
    --------
    >>> system = AeroelasticSystem(case)
    >>> speeds = np.linspace(1.5, 2.5, 1000)
    >>> result = integrate_batch(system.vector_fields(speeds), system.initial_state(),
    ...                          dt=0.02, n_steps=10_000, window=5_000)

    Growth or decay of the plunge oscillation, from its last two peaks:

    >>> result = integrate_batch(..., signal=system.labels.index("h"))
    >>> growing = result.last_peak > result.previous_peak
    """
    if isinstance(fields, VectorField):
        fields = [fields]
    stack = fields if isinstance(fields, FieldStack) else FieldStack.of(fields)
    template = stack.template
    n = template.size
    y0_values = np.asarray(y0s, dtype=float)
    m = len(stack)
    if m == 1 and y0_values.ndim == 2:
        # One field given: the batch size comes from the initial states.
        m = y0_values.shape[0]
        stack = FieldStack(
            matrices=np.broadcast_to(stack.matrices, (m, n, n)),
            vectors=np.broadcast_to(stack.vectors, (m,) + stack.vectors.shape[1:]),
            parameters=np.broadcast_to(stack.parameters, (m,) + stack.parameters.shape[1:]),
            template=template,
        )
    check_bool("fma", fma)
    check_range("dt", dt, above=0.0)
    check_range("n_steps", n_steps, at_least=1)
    check_range("window", window, at_least=1, at_most=n_steps)
    check_range("block", block, at_least=1)
    if signal is not None and (
        isinstance(signal, bool) or not isinstance(signal, int | np.integer) or not 0 <= signal < n
    ):
        raise ParameterError(
            f"signal = {signal!r} is out of range: None or a state index 0 <= signal < {n} is needed"
        )
    bounds = np.full(n, np.inf) if bound is None else np.asarray(bound, dtype=float)
    bounds = np.broadcast_to(bounds, (n,)).copy()
    check_fixed_step(RK4, stack.matrices, float(dt))
    kernel = codegen.batch_kernel(RK4, template, fma=fma)
    inputs = (
        _lanes_last("matrices", stack.matrices, m, (n, n)),
        _lanes_last("vectors", stack.vectors, m, stack.vectors.shape[1:]),
        _lanes_last("parameters", stack.parameters, m, stack.parameters.shape[1:]),
        float(dt),
        int(n_steps),
        int(window),
        bounds,
        int(block),
        -1 if signal is None else int(signal),
    )
    # what a run carries from one call to the next (the state starts as y0), and the outputs
    carried = (_lanes_last("y0s", y0_values, m, (n,)).copy(),) + tuple(
        np.zeros((n, m)) for _ in range(3)
    )
    final, max_abs, mean_square = (np.empty((n, m)) for _ in range(3))
    status = np.zeros(m, dtype=np.int64)
    steps = np.full(m, int(n_steps), dtype=np.int64)
    count = np.zeros(m, dtype=np.int64)
    times, values = np.full((2, m), np.nan), np.full((2, m), np.nan)
    outputs = (final, max_abs, mean_square, status, steps, count, times, values)
    first, per_call = 1, first_call_steps(m, n)
    while first <= n_steps:
        last = min(int(n_steps), first + per_call - 1)
        started = perf_counter()
        # a signal waits for the end of the call (CALL_SECONDS): its handler may raise, which
        # inside the call, or as it returns, crashed the process
        with python_handlers_deferred():
            kernel(*inputs, first, last, *carried, *outputs)
        per_call = next_call_steps(last - first + 1, perf_counter() - started)
        first = last + 1
    peaks = {}
    if signal is not None:
        peaks = {
            "signal": int(signal),
            "peak_count": count,
            "last_peak": values[0].copy(),
            "last_peak_time": times[0].copy(),
            "previous_peak": values[1].copy(),
            "previous_peak_time": times[1].copy(),
        }
    return BatchResult(
        final_state=final.T.copy(),
        max_abs=max_abs.T.copy(),
        mean_square=mean_square.T.copy(),
        status=status,
        steps=steps,
        dt=float(dt),
        n_steps=int(n_steps),
        window=int(window),
        **peaks,
    )
