"""JSON text of the FMU string parameters (seam, schedule)."""
from __future__ import annotations

import json

__all__ = ["dumps", "loads"]


def dumps(value: object) -> str:
    """Compact JSON text.

    Parameters
    ----------
    value : object
        Anything :func:`json.dumps` accepts.

    Returns
    -------
    str
        JSON without spaces after separators.
    """
    return json.dumps(value, separators=(",", ":"))


def loads(text: str, error: type[Exception], what: str) -> object:
    """Parse JSON text; raise ``error`` naming ``what`` if it is not valid JSON.

    Parameters
    ----------
    text : str
        The JSON text.
    error : type of Exception
        Raised (with one message argument) when ``text`` is not valid JSON.
    what : str
        Names the text in the message (``"seam"``).

    Returns
    -------
    object
        The parsed value.

    Raises
    ------
    error
        ``"<what>: not valid JSON (...)"``.
    """
    try:
        return json.loads(text)
    except (TypeError, json.JSONDecodeError) as exc:
        raise error(f"{what}: not valid JSON ({exc})") from None
