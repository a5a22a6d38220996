"""Where independent tasks run: in this process, on local worker processes, or on Dask.

:func:`run_tasks` is the one entry point for local work: it calls a picklable ``function`` once for
each tuple of ``arguments``, in this process (one worker, or one task) or on a
:class:`~aeroharvest.processes.LocalPool` whose workers die with this process, and hands each
result to ``arrived`` as it comes. SIGINT and SIGTERM stop it at once (the workers are killed,
queued tasks dropped) and raise :class:`~aeroharvest.processes.Interrupted`; a pool whose worker
died (killed, perhaps for memory) is rebuilt for the tasks left, :data:`POOL_RESTARTS` times, before
:class:`SweepError`. Sweeps run their batches through it, and the paper's reproduction its jobs.
:func:`run_dask` runs tasks on a Dask cluster instead.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from concurrent.futures import Future, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from aeroharvest.processes import LocalPool, signals_ignored, stop_on_signals

log = logging.getLogger("aeroharvest.sweeps")

#: The most local worker processes a sweep starts (each one is forked at once).
MAX_WORKERS = 256
#: How often the local worker pool is rebuilt after a worker died, before the run gives up.
POOL_RESTARTS = 2

#: What :func:`run_tasks` calls with each result as it arrives: ``arrived(index, result)``, the
#: index being the position of the task's arguments.
Arrived = Callable[[int, Any], None]


class SweepError(RuntimeError):
    """A sweep that could not finish for a reason other than its input (its workers kept dying)."""


def interruption_of(exc: BaseException) -> KeyboardInterrupt | None:
    """The Ctrl-C (or SIGTERM) that ``exc`` is or hides, if any.

    A signal handled while a compiled (Numba) function returns comes out as a ``SystemError``
    caused by the handler's ``KeyboardInterrupt``: it must stop the sweep, not become a failed
    point.

    Parameters
    ----------
    exc : BaseException
        An exception caught.

    Returns
    -------
    KeyboardInterrupt or None
        The interruption in ``exc``'s chain of causes and contexts, or None.
    """
    seen: BaseException | None = exc
    while seen is not None:
        if isinstance(seen, KeyboardInterrupt):
            return seen
        seen = seen.__cause__ or seen.__context__
    return None


def reraise_interruption(exc: BaseException) -> None:
    """Raise the interruption ``exc`` is or hides (see :func:`interruption_of`), if any."""
    interruption = interruption_of(exc)
    if interruption is not None:
        raise interruption


def run_tasks(
    function: Callable[..., Any],
    arguments: Sequence[tuple],
    *,
    workers: int,
    arrived: Arrived,
    unit: str = "tasks",
) -> None:
    """Call ``function(*args)`` for every ``args`` of ``arguments``; each result to ``arrived``.

    Parameters
    ----------
    function : callable
        A module-level (picklable) function.
    arguments : sequence of tuple
        The arguments of each call; the tasks are independent.
    workers : int
        Local worker processes; with 1 (or a single task) everything runs in this process.
    arrived : callable
        Called in this process as ``arrived(index, result)`` as each task finishes (in the order
        they finish), ``index`` being the task's position in ``arguments``.
    unit : str, optional
        What a task is, in the messages (``"batches"``, ``"jobs"``).

    Raises
    ------
    aeroharvest.processes.Interrupted
        On SIGINT or SIGTERM, once the workers are stopped.
    SweepError
        If a worker died :data:`POOL_RESTARTS` + 1 times.
    """
    with stop_on_signals():
        if workers == 1 or len(arguments) <= 1:
            try:
                for index, args in enumerate(arguments):
                    arrived(index, function(*args))
            except SystemError as exc:  # a signal handled as a compiled function returned
                reraise_interruption(exc)
                raise
            return
        _run_pool(function, arguments, workers, arrived, unit)


def _run_pool(
    function: Callable[..., Any],
    arguments: Sequence[tuple],
    workers: int,
    arrived: Arrived,
    unit: str,
) -> None:
    """The tasks on local worker processes; a pool whose worker died is rebuilt for the rest."""
    pending = list(range(len(arguments)))
    for attempt in range(POOL_RESTARTS + 1):
        pool = LocalPool(min(workers, len(pending)))
        futures: dict[Future, int] = {}
        finished: set[Future] = set()
        try:
            futures = {pool.submit(function, *arguments[k]): k for k in pending}
            for future in as_completed(futures):
                arrived(futures[future], future.result())
                finished.add(future)
            pool.close()
            return
        except BrokenProcessPool:
            # keep what finished before the pool broke, then run the rest on a new pool
            for future, k in futures.items():
                if future not in finished and future.done() and not future.cancelled():
                    if future.exception() is None:
                        arrived(k, future.result())
                        finished.add(future)
            pending = [k for future, k in futures.items() if future not in finished]
            with signals_ignored():
                pool.stop()
            if attempt == POOL_RESTARTS:
                raise SweepError(
                    f"a worker process died {POOL_RESTARTS + 1} times (killed, perhaps for "
                    f"memory); {len(pending)} {unit} are not computed"
                ) from None
            log.warning(
                "a worker process died; %d %s left, on a new pool of workers", len(pending), unit
            )
        except BaseException:
            with signals_ignored():
                pool.stop()
            raise


def run_dask(
    client: Any, function: Callable[..., Any], arguments: Sequence[tuple], arrived: Arrived
) -> None:
    """:func:`run_tasks` on the cluster of a ``dask.distributed.Client`` (all tasks at once).

    Parameters
    ----------
    client : dask.distributed.Client
        The cluster's client.
    function : callable
        A function the workers can import.
    arguments : sequence of tuple
        The arguments of each call.
    arrived : callable
        ``arrived(index, result)``, as in :func:`run_tasks`.
    """
    from distributed import as_completed as dask_completed

    if not arguments:
        return
    futures = client.map(function, *zip(*arguments, strict=True), pure=False)
    index = {future.key: k for k, future in enumerate(futures)}
    try:
        for future in dask_completed(futures):
            arrived(index[future.key], future.result())
    except BaseException:
        with signals_ignored():
            client.cancel(futures)
        raise


#: How long :func:`dask_client` waits for a scheduler to accept and to greet, in seconds.
CONNECT_SECONDS = 10.0


def _greeting_problem(host: str, port: int, seconds: float) -> str | None:
    """Why ``host:port`` is not a Dask scheduler, or None: one that accepts a connection sends its
    handshake at once (8 bytes of length, 8 of frame count, the frames' lengths, then a msgpack map
    with ``compression``); a server of another protocol sends nothing (HTTP) or something else,
    which Dask's client would wait on for ever or read as frames of exabytes."""
    import socket

    try:
        probe = socket.create_connection((host, port), timeout=seconds)
    except TimeoutError:
        return f"no answer in {seconds:g} s"
    except OSError as exc:
        return exc.strerror or type(exc).__name__
    with probe:
        probe.settimeout(seconds)
        received = b""
        try:
            while len(received) < 24:
                chunk = probe.recv(4096)
                if not chunk:
                    break
                received += chunk
        except TimeoutError:
            pass
        except OSError as exc:
            return exc.strerror or type(exc).__name__
    if not received:
        return f"the server there sent nothing in {seconds:g} s: it is not a Dask scheduler"
    total, frames = (int.from_bytes(received[k : k + 8], "little") for k in (0, 8))
    if not (0 < total < 2**20 and 0 < frames < 64 and b"compression" in received):
        return "the server there does not speak Dask's protocol: it is not a Dask scheduler"
    return None


def dask_client(address: str, timeout: float = CONNECT_SECONDS) -> Any:
    """A ``distributed.Client`` of the Dask scheduler at ``address`` (``tcp://HOST:PORT``), checked
    first to be one, so that a wrong address is an error in seconds (never a hang).

    Parameters
    ----------
    address : str
        The scheduler's address.
    timeout : float, optional
        Seconds to wait for the connection and for the scheduler's greeting.

    Returns
    -------
    distributed.Client
        Not the default client (xarray must not find it once closed).

    Raises
    ------
    ParameterError
        Dask is not installed, the address is malformed, nothing answers there, or what answers is
        not a Dask scheduler; the message says which.
    """
    from aeroharvest.validation import ParameterError

    try:
        from distributed import Client
        from distributed.comm.addressing import parse_address, parse_host_port
    except ImportError:
        raise ParameterError("the scheduler needs Dask: pip install 'aeroharvest[dask]'") from None

    def refused(reason: str) -> ParameterError:
        return ParameterError(
            f"scheduler = {address!r}: cannot connect ({reason}); give tcp://HOST:PORT of a "
            "running Dask scheduler",
            field="scheduler",
        )

    try:
        protocol, location = parse_address(address)
        host, port = parse_host_port(location)
    except (ValueError, TypeError) as exc:
        raise refused(" ".join(str(exc).split()) or type(exc).__name__) from None
    if protocol != "tcp":
        raise refused(f"the protocol {protocol!r} is not tcp")
    if port is None or not 0 < int(port) < 65536:
        raise refused(f"port {port} is not 1 to 65535")
    problem = _greeting_problem(host, int(port), timeout)
    if problem is not None:
        raise refused(problem)
    try:
        return Client(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise refused(" ".join(str(exc).split()) or type(exc).__name__) from None
