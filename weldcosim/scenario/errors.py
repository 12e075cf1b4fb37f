"""Scenario errors and typed access to a TOML table.

Every error names the file, the key, what was expected and what was found
(``paper_case1.toml: run.step: expected a number > 0, found -0.01``).
"""
from __future__ import annotations

import difflib
import math
import tomllib
from pathlib import Path
from typing import Literal, Sequence, overload

__all__ = ["ScenarioError", "Reader", "suggestion", "parse_toml"]


def parse_toml(text: str, where: object) -> dict:
    """TOML text as tables; every way it can be wrong is one :class:`ScenarioError` naming ``where``.

    Parameters
    ----------
    text : str
        The TOML document.
    where : object
        The file (or option) named in the message.

    Returns
    -------
    dict

    Raises
    ------
    ScenarioError
        ``WHERE: not valid TOML: …`` for a syntax error (with its line and column) and for
        arrays or tables nested deeper than the parser can follow.
    """
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{where}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"{where}: not valid TOML: arrays or tables nested too deep for the parser "
                            f"(hundreds of levels; a scenario needs a few)") from None


class ScenarioError(ValueError):
    """A scenario file is wrong; the message names the file and the key."""


def suggestion(name: str, choices: Sequence[str]) -> str:
    """``" (did you mean 'x'?)"`` for the closest of ``choices``, or ``""``.

    Parameters
    ----------
    name : str
        What was given.
    choices : sequence of str
        What is allowed.

    Returns
    -------
    str
    """
    close = difflib.get_close_matches(name, list(choices), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


class Reader:
    """Typed access to a TOML table with errors that say file, key, expected, found.

    Parameters
    ----------
    path : Path
        The file (relative file names in it are resolved against its folder).
    table : dict
        The table's contents.
    prefix : str
        The table's dotted key (``"components.sensor"``), used in messages.
    label : str, optional
        How the source is named in messages (default: the path).
    """

    def __init__(self, path: Path, table: dict, prefix: str = "", label: str | None = None) -> None:
        self.path, self.table, self.prefix = path, table, prefix
        self.label = label if label is not None else str(path)

    def err(self, key: str, msg: str) -> ScenarioError:
        """A :class:`ScenarioError` for ``key`` of this table (to raise).

        Parameters
        ----------
        key : str
            Key in this table (``""``: the table itself).
        msg : str
            What is wrong.

        Returns
        -------
        ScenarioError
            ``"<label>: <prefix>.<key>: <msg>"``.
        """
        where = f"{self.prefix}.{key}" if self.prefix and key else (key or self.prefix)
        return ScenarioError(f"{self.label}: {where}: {msg}")

    def check_keys(self, allowed: Sequence[str]) -> None:
        """Refuse a key that is not in ``allowed`` (suggesting the nearest).

        Parameters
        ----------
        allowed : sequence of str
            The keys this table may have.

        Raises
        ------
        ScenarioError
            For the first unknown key.
        """
        for k in self.table:
            if k not in allowed:
                hint = suggestion(k, allowed) or f"; allowed: {', '.join(allowed)}"
                raise self.err(k, f"unknown key{hint}")

    def number(self, key: str, default: float | None = None, positive: bool = False,
               nonneg: bool = False) -> float:
        """A finite number (``default`` when absent; required when ``default`` is None).

        Parameters
        ----------
        key : str
            Key in this table.
        default : float, optional
            Value when the key is absent; None makes it required.
        positive : bool
            Require a value > 0.
        nonneg : bool
            Require a value >= 0.

        Returns
        -------
        float

        Raises
        ------
        ScenarioError
            When it is missing and required, not a finite number, or out of range.
        """
        if key not in self.table:
            if default is None:
                raise self.err(key, "missing; expected a number")
            return default
        v = self.table[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.err(key, f"expected a finite number, found {v!r}")
        if positive and v <= 0:
            raise self.err(key, f"expected a number > 0, found {v!r}")
        if nonneg and v < 0:
            raise self.err(key, f"expected a number >= 0, found {v!r}")
        return float(v)

    def angle(self, key: str, default: float | None = None) -> float:
        """``key`` [rad] or ``key_deg`` [deg], in rad.

        Parameters
        ----------
        key : str
            Key in this table (without ``_deg``).
        default : float, optional
            Value [rad] when both are absent; None makes it required.

        Returns
        -------
        float
            The angle [rad].

        Raises
        ------
        ScenarioError
            When both keys are given, or the value is not a finite number.
        """
        if key in self.table and f"{key}_deg" in self.table:
            raise self.err(key, f"give either {key} [rad] or {key}_deg [deg], not both")
        if f"{key}_deg" in self.table:
            return math.radians(self.number(f"{key}_deg"))
        return self.number(key, default)

    def string(self, key: str, default: str | None = None, choices: Sequence[str] | None = None) -> str:
        """A string, optionally one of ``choices``.

        Parameters
        ----------
        key : str
            Key in this table.
        default : str, optional
            Value when absent; None makes it required.
        choices : sequence of str, optional
            The values allowed.

        Returns
        -------
        str

        Raises
        ------
        ScenarioError
            When it is missing and required, not a string, or not one of ``choices``.
        """
        if key not in self.table:
            if default is None:
                raise self.err(key, "missing; expected a string")
            return default
        v = self.table[key]
        if not isinstance(v, str):
            raise self.err(key, f"expected a string, found {v!r}")
        if choices and v not in choices:
            raise self.err(key, f"expected one of {', '.join(choices)}, found {v!r}{suggestion(v, choices)}")
        return v

    @overload
    def sub(self, key: str, required: Literal[True]) -> "Reader": ...
    @overload
    def sub(self, key: str, required: bool = False) -> "Reader | None": ...

    def sub(self, key: str, required: bool = False) -> "Reader | None":
        """The sub-table ``key`` as a Reader.

        Parameters
        ----------
        key : str
            Key in this table.
        required : bool
            Raise when it is absent.

        Returns
        -------
        Reader or None
            None when absent and not required.

        Raises
        ------
        ScenarioError
            When it is absent and required, or not a table.
        """
        if key not in self.table:
            if required:
                raise self.err(key, "missing table")
            return None
        v = self.table[key]
        if not isinstance(v, dict):
            raise self.err(key, f"expected a table, found {v!r}")
        return Reader(self.path, v, f"{self.prefix}.{key}" if self.prefix else key, self.label)

    def sub_or_empty(self, key: str) -> "Reader":
        """The sub-table ``key``, or an empty one.

        Parameters
        ----------
        key : str
            Key in this table.

        Returns
        -------
        Reader

        Raises
        ------
        ScenarioError
            When it is not a table.
        """
        return self.sub(key) or Reader(self.path, {}, f"{self.prefix}.{key}" if self.prefix else key, self.label)

    def file(self, key: str) -> Path:
        """An existing file, relative to the scenario file's folder.

        Parameters
        ----------
        key : str
            Key in this table (a string: the file name).

        Returns
        -------
        Path

        Raises
        ------
        ScenarioError
            When it is missing, not a string, or the file does not exist.
        """
        p = Path(self.string(key))
        p = p if p.is_absolute() else self.path.parent / p
        if not p.is_file():
            raise self.err(key, f"file {p} not found")
        return p
