"""Validation of user input: every message names the field, the value and what is allowed."""

from __future__ import annotations

import math
from numbers import Real


class ParameterError(ValueError):
    """A parameter, a case-file entry or an option has a value that is not allowed.

    A :class:`ValueError`. Its message names the key, the value and what is allowed.

    Parameters
    ----------
    message : str
        What is wrong and what is allowed, in words.
    field : str or None, optional
        The field (``harvester.lam``, ``flutter.max_speed``, ``speed``), as the library names it;
        the command line turns it into the flag the user typed.
    value : object, optional
        The value refused.
    allowed : object, optional
        What is allowed (a range in words, or the choices).

    Examples
    --------
    >>> import aeroharvest as ah
    >>> try:
    ...     ah.Harvester(kappa=5e-6, lam=-1.0, eta=3.66e-9)
    ... except ah.ParameterError as error:
    ...     print(error)
    ...     print(error.field, error.value, error.allowed)
    harvester.lam = -1.0 is out of range: allowed is > 0
    harvester.lam -1.0 > 0
    """

    def __init__(
        self, message: str, *, field: str | None = None, value: object = None, allowed=None
    ) -> None:
        super().__init__(message)
        self.field = field
        self.value = value
        self.allowed = allowed

    def __reduce__(self):
        # the attributes go with the error to another process (a sweep's worker)
        return (type(self), self.args, self.__dict__)


def check_real(field: str, value: object) -> float:
    """Return ``value`` as a finite float, or raise naming ``field``."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ParameterError(
            f"{field} = {value!r} has type {type(value).__name__}: a real number is required",
            field=field,
            value=value,
            allowed="a real number",
        )
    try:
        number = float(value)
    except OverflowError:  # an integer beyond the range of floats
        number = math.inf
    if not math.isfinite(number):
        raise ParameterError(
            f"{field} = {value!r} is not finite: a finite real number is required",
            field=field,
            value=value,
            allowed="a finite real number",
        )
    return number


#: The largest whole number a setting may be (2^53, the last one a double holds exactly).
MAX_WHOLE = 2**53


def _check_not_too_large(field: str, value: int) -> None:
    """A count no computation reaches, and more than the compiled code's 64-bit integers hold."""
    if abs(value) > MAX_WHOLE:
        raise ParameterError(
            f"{field} = {value!r} is too large: a whole number up to 2^53 ({MAX_WHOLE:.3g})",
            field=field,
            value=value,
            allowed=f"<= {MAX_WHOLE}",
        )


def check_range(
    field: str,
    value: object,
    *,
    above: float | None = None,
    at_least: float | None = None,
    below: float | None = None,
    at_most: float | None = None,
    meaning: str = "",
) -> float:
    """Return ``value`` as float after checking it lies in the stated range.

    ``above``/``below`` are strict bounds, ``at_least``/``at_most`` inclusive ones.
    """
    number = check_real(field, value)
    if isinstance(value, int) and not isinstance(value, bool):
        _check_not_too_large(field, value)
    bounds = []
    ok = True
    if above is not None:
        bounds.append(f"> {above:g}")
        ok &= number > above
    if at_least is not None:
        bounds.append(f">= {at_least:g}")
        ok &= number >= at_least
    if below is not None:
        bounds.append(f"< {below:g}")
        ok &= number < below
    if at_most is not None:
        bounds.append(f"<= {at_most:g}")
        ok &= number <= at_most
    if not ok:
        allowed = " and ".join(bounds)
        extra = f" ({meaning})" if meaning else ""
        raise ParameterError(
            f"{field} = {value!r} is out of range: allowed is {allowed}{extra}",
            field=field,
            value=value,
            allowed=allowed,
        )
    return number


def check_whole(field: str, value: object, at_least: int = 1) -> int:
    """Return ``value`` after checking it is a whole number from ``at_least`` to 2^53."""
    if isinstance(value, bool) or not isinstance(value, int) or value < at_least:
        raise ParameterError(
            f"{field} = {value!r} is out of range: a whole number >= {at_least}",
            field=field,
            value=value,
            allowed=f"a whole number >= {at_least}",
        )
    _check_not_too_large(field, value)
    return value


def check_bool(field: str, value: object) -> bool:
    """Return ``value`` if it is True or False, or raise naming ``field``."""
    if not isinstance(value, bool):
        raise ParameterError(
            f"{field} = {value!r}: true or false", field=field, value=value, allowed=(True, False)
        )
    return value


def check_choice(field: str, value: object, choices: tuple[str, ...]) -> str:
    """Return ``value`` if it is one of ``choices``, or raise listing them."""
    if not isinstance(value, str) or value not in choices:
        listed = ", ".join(repr(c) for c in choices)
        raise ParameterError(
            f"{field} = {value!r} is not allowed: choose one of {listed}",
            field=field,
            value=value,
            allowed=tuple(choices),
        )
    return value
