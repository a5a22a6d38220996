"""Progress on stderr of what runs longer than a few seconds: a bar whose elapsed time moves even
inside one long compiled call (the kernels release the GIL, so a thread can refresh it)."""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterator
from typing import Any

from aeroharvest.cli.costs import PROGRESS_AFTER, Work, format_duration


@contextlib.contextmanager
def ticking(bar: Any, every: float = 1.0) -> Iterator[None]:
    """Refresh ``bar`` (a tqdm bar) every ``every`` seconds from a thread while inside, so that
    its elapsed time moves during a long compiled call (the kernels release the GIL)."""
    if getattr(bar, "disable", True):
        yield
        return
    done = threading.Event()

    def tick() -> None:
        while not done.wait(every):
            bar.refresh()

    thread = threading.Thread(target=tick, name="aeroharvest-progress", daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()


@contextlib.contextmanager
def running(what: str, work: Work) -> Iterator[None]:
    """A line on stderr that counts the time of one long compiled call (``simulate``'s run), when
    ``work`` is estimated at :data:`PROGRESS_AFTER` or more."""
    if work.wall < PROGRESS_AFTER:
        yield
        return
    from aeroharvest.display import progress_bar

    with (
        progress_bar(
            desc=f"{what} (estimated {format_duration(work.wall)})",
            bar_format="{desc}: {elapsed} so far",
            disable=None,
            leave=False,
        ) as bar,
        ticking(bar),
    ):
        yield


@contextlib.contextmanager
def settling_bar(max_time: float) -> Iterator[Any]:
    """``lco``'s settling on stderr: the time run of ``max_time`` at most, its elapsed time moving
    within a chunk; yields the ``progress(elapsed, max_time)`` callback of ``limit_cycle``."""
    from aeroharvest.display import progress_bar

    with (
        progress_bar(
            total=max_time,
            desc="lco settling",
            bar_format="{desc}: {bar} t = {n:.0f} of {total:.0f} at most [{elapsed}]",
            disable=None,
            leave=False,
        ) as bar,
        ticking(bar),
    ):

        def progress(elapsed: float, _total: float) -> None:
            bar.update(elapsed - bar.n)

        yield progress
