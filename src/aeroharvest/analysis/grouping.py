"""Run a batch computation group by group: cases that share a compiled kernel go together."""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from typing import TypeVar

Item = TypeVar("Item")
Result = TypeVar("Result")


def grouped(
    items: Sequence[Item],
    key: Callable[[Item], Hashable],
    run: Callable[[list[Item]], list[Result]],
) -> list[Result]:
    """``run`` on each group of ``items`` with equal ``key``, the results back in ``items``' order."""
    groups: dict[Hashable, list[int]] = {}
    for position, item in enumerate(items):
        groups.setdefault(key(item), []).append(position)
    out: list = [None] * len(items)
    for positions in groups.values():
        found = run([items[p] for p in positions])
        for position, result in zip(positions, found, strict=True):
            out[position] = result
    return out


def kernel_key(case, systems: dict | None = None) -> tuple:
    """Cases with equal keys run in one batch kernel: one state layout, one vector-field signature.
    ``systems`` (by case) keeps the system built for the signature, for the batch to reuse."""
    from aeroharvest.model import AeroelasticSystem

    system = AeroelasticSystem(case)
    if systems is not None:
        systems[case] = system
    return (system.driven_labels, system.signature)  # a forcing's phase states included


def kernel_keys(systems: dict | None = None) -> Callable[[Hashable], tuple]:
    """:func:`kernel_key` with a memo of its own, for one batch call: a sweep repeats each case at
    many speeds, and building the case's system for its signature costs far more than hashing
    the (frozen) case, which costs more than a look-up by identity."""
    memo: dict[Hashable, tuple] = {}
    by_id: dict[int, tuple] = {}  # (case, key): the case kept, so that its id is not reused

    def key(case) -> tuple:
        seen = by_id.get(id(case))
        if seen is not None and seen[0] is case:
            return seen[1]
        found = memo.get(case)
        if found is None:
            found = memo[case] = kernel_key(case, systems)
        by_id[id(case)] = (case, found)
        return found

    return key
