"""FMI 2.0 variable types and the Python values they accept — the one rule.

The master checks a parameter or start value before it sets it, and the
scenario loader checks a component's parameters before any FMU runs; both
call :func:`check_value`, so a value is accepted or refused, with the same
words, everywhere.
"""
from __future__ import annotations

import math
from typing import cast

__all__ = ["FMI_TYPES", "INT32_MIN", "INT32_MAX", "check_value", "expected_text"]

FMI_TYPES: dict[str, tuple[type, ...]] = {
    "Real": (int, float),
    "Integer": (int,),
    "Boolean": (bool,),
    "String": (str,),
}
"""Python types accepted for each FMI 2.0 type (``bool`` only for Boolean)."""

INT32_MIN, INT32_MAX = -2**31, 2**31 - 1
"""Range of an FMI 2.0 Integer (a C ``int``)."""

_NOUNS = {"Real": "a number", "Integer": "an integer", "Boolean": "true or false", "String": "a string"}


def expected_text(fmi_type: str, unit: str | None = None) -> str:
    """What a value of ``fmi_type`` is, in words (``'a number [m]'``).

    Parameters
    ----------
    fmi_type : str
        ``"Real"``, ``"Integer"``, ``"Boolean"`` or ``"String"``.
    unit : str, optional
        Unit appended in brackets.

    Returns
    -------
    str
    """
    return _NOUNS[fmi_type] + (f" [{unit}]" if unit else "")


def check_value(fmi_type: str, value: object, unit: str | None = None) -> object:
    """Check that ``value`` can be set as an FMI ``fmi_type``; return it normalised.

    Parameters
    ----------
    fmi_type : str
        ``"Real"``, ``"Integer"``, ``"Boolean"`` or ``"String"``.
    value : object
        The Python value (from a scenario file, the command line or code).
    unit : str, optional
        The variable's unit, named in the error message.

    Returns
    -------
    object
        ``float(value)`` for a Real, else ``value``.

    Raises
    ------
    ValueError
        ``"expected <what>, found <value>"``: a bool where a number is
        expected, a non-finite Real, an Integer beyond 32 bits, a wrong type.
    """
    if fmi_type not in FMI_TYPES:
        raise ValueError(f"unknown FMI type {fmi_type!r}: expected one of {', '.join(FMI_TYPES)}")
    ok = isinstance(value, FMI_TYPES[fmi_type]) and (fmi_type == "Boolean" or not isinstance(value, bool))
    if not ok:
        raise ValueError(f"expected {expected_text(fmi_type, unit)}, found {value!r}")
    if fmi_type == "Real":
        value = float(cast(float, value))        # an int or a float: checked above
        if not math.isfinite(value):
            raise ValueError(f"expected a finite number{f' [{unit}]' if unit else ''}, found {value!r}")
    if fmi_type == "Integer" and not INT32_MIN <= cast(int, value) <= INT32_MAX:
        raise ValueError(f"expected an integer within the 32-bit range of an FMI Integer, found {value}")
    return value
