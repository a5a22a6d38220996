"""Values written with their unit (``"12.5 cm"``, ``"1.8 kN/m"``, ``"100 nF"``), read with pint.

Only an SI case file's strings come here, so pint (0.3 s to import, as long again to build its
registry) is imported on the first one and never by a command that does not need it.
"""

from __future__ import annotations

import functools

from aeroharvest.validation import ParameterError


@functools.cache
def _registry():
    import pint

    return pint.UnitRegistry(autoconvert_offset_to_baseunit=True)


def in_unit(key: str, text: str, unit: str, source: str = "") -> float:
    """The number ``text`` (a value with its unit) is, in ``unit``.

    Parameters
    ----------
    key : str
        The case-file key, named in a mistake's message.
    text : str
        A number and a unit in pint's notation (``"12.5 cm"``, ``"1.8 kN/m"``, ``"5 deg"``); a bare
        number is in ``unit`` itself.
    unit : str
        The key's SI unit (``""`` for a pure number; radians count as pure numbers).
    source : str, optional
        Where the value came from.

    Returns
    -------
    float
        The value in ``unit``.

    Raises
    ------
    ParameterError
        For text that is not a quantity, or a unit of another dimension than ``unit``'s.

    Examples
    --------
    >>> from aeroharvest.model.quantity import in_unit
    >>> in_unit("structure.k_h", "1.8 kN/m", "N/m"), in_unit("structure.b", "12.5 cm", "m")
    (1800.0, 0.125)
    """
    import pint

    where = f"{source}: " if source else ""
    registry = _registry()
    wanted = registry.Unit(unit) if unit else registry.dimensionless
    try:
        quantity = registry.Quantity(text)
    except (pint.errors.PintError, ValueError, TypeError, AttributeError, SyntaxError) as exc:
        raise ParameterError(
            f"{where}{key} = {text!r} is not a number with a unit ({exc}); write e.g. "
            f'"{_example(unit)}"',
            field=key,
            value=text,
            allowed=f"a number in {unit or 'no unit'}, or a string with a unit",
        ) from None
    if not isinstance(quantity, registry.Quantity):  # "3" alone is a plain number
        quantity = registry.Quantity(quantity, wanted)
    elif quantity.dimensionless and quantity.units == registry.dimensionless:
        quantity = quantity * wanted  # a bare number is in the key's unit
    elif not unit:  # pint takes angles for pure numbers: "20 deg" is not an a of 0.349
        raise ParameterError(
            f"{where}{key} = {text!r}: {key} is a pure number, without a unit",
            field=key,
            value=text,
            allowed="a number",
        )
    elif "rad" in unit and "hertz" in str(quantity.units):  # 1 Hz is 2 pi rad/s, not 1 rad/s
        raise ParameterError(
            f"{where}{key} = {text!r}: give an angular rate ({unit}, deg/s), not a frequency in "
            "Hz (f Hz is 2 pi f rad/s)",
            field=key,
            value=text,
            allowed=f"a quantity in {unit}",
        )
    elif unit == "Hz" and "radian" in str(quantity.units):  # 1 rad/s is 1/(2 pi) Hz
        raise ParameterError(
            f"{where}{key} = {text!r}: give a frequency (Hz, kHz), not an angular rate "
            "(w rad/s is w / (2 pi) Hz)",
            field=key,
            value=text,
            allowed="a quantity in Hz",
        )
    try:
        converted = quantity.to(wanted)
    except pint.errors.DimensionalityError:
        raise ParameterError(
            f"{where}{key} = {text!r} has the unit {quantity.units:~} ({_dimension(quantity)}): "
            f"{key} is in {unit or 'no unit'} ({_dimension(registry.Quantity(1.0, wanted))})",
            field=key,
            value=text,
            allowed=f"a quantity in {unit or 'no unit'}",
        ) from None
    magnitude = converted.magnitude
    if not isinstance(magnitude, int | float) or isinstance(magnitude, bool):
        raise ParameterError(
            f"{where}{key} = {text!r} is not a single number with a unit",
            field=key,
            value=text,
        )
    return float(magnitude)


def _dimension(quantity) -> str:
    text = str(quantity.dimensionality)
    return "no dimension" if text == "dimensionless" else text


def _example(unit: str) -> str:
    return f"1.5 {unit}" if unit else "0.25"
