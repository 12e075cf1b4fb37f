"""Case 1 platform law: a twist schedule planned off-line (paper Table 1).

A schedule is a list of rows [t_start, t_end, v_P, omega_P] in s, s, m/s,
rad/s, contiguous in time; before the first and after the last row the
platform stands still.
"""
from __future__ import annotations

import bisect
import math
from typing import cast

from . import jsontext

__all__ = ["Schedule", "ScheduleError", "TABLE_1"]

TABLE_1 = [
    [0.0, 20.0, 0.00659, 0.0],
    [20.0, 60.0, 0.01973, 0.0393],
    [60.0, 120.0, 0.0, -0.0262],
    [120.0, 140.0, 0.00413, 0.0],
]
"""Table 1 of the paper, as printed (rounded omega_P values kept; docs/model.md §10)."""

_EPS = 1e-9   # s; a command starting at 20 s applies from 20 s even with rounding in t


class ScheduleError(ValueError):
    """A schedule is malformed; the message says which row and what was expected."""


class Schedule:
    """Piecewise-constant platform twist over time.

    Parameters
    ----------
    rows : list of [t_start, t_end, v_P, omega_P]
        Rows in s, s, m/s, rad/s, contiguous in time (each row starts where
        the previous one ends).

    Raises
    ------
    ScheduleError
        Naming the first malformed row.
    """

    def __init__(self, rows: list[list[float]]) -> None:
        if not isinstance(rows, list) or not rows:
            raise ScheduleError("schedule: expected a non-empty list of rows [t_start, t_end, v_P, omega_P]")
        prev_end = None
        for i, row in enumerate(rows):
            if (not isinstance(row, (list, tuple)) or len(row) != 4
                    or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                           for v in row)):
                raise ScheduleError(f"schedule[{i}]: expected 4 finite numbers "
                                    f"[t_start s, t_end s, v_P m/s, omega_P rad/s], found {row!r}")
            if row[1] <= row[0]:
                raise ScheduleError(f"schedule[{i}]: t_end ({row[1]}) must be after t_start ({row[0]})")
            if prev_end is not None and abs(row[0] - prev_end) > 1e-12:
                raise ScheduleError(f"schedule[{i}]: t_start ({row[0]}) must equal the previous row's t_end ({prev_end})")
            prev_end = row[1]
        self.rows = [list(map(float, r)) for r in rows]
        self._starts = [r[0] for r in self.rows]

    def at(self, t: float) -> tuple[float, float]:
        """Commanded twist at time t (zero before the first and after the last row).

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        (v_P, omega_P) : tuple of float
            Forward speed [m/s] and yaw rate [rad/s].
        """
        i = bisect.bisect_right(self._starts, t + _EPS) - 1
        if i < 0 or t + _EPS >= self.rows[i][1]:
            return 0.0, 0.0
        return self.rows[i][2], self.rows[i][3]

    def to_json(self) -> str:
        """The rows as a compact JSON string (the platform controller's ``schedule`` parameter).

        Returns
        -------
        str
        """
        return jsontext.dumps(self.rows)

    @classmethod
    def from_json(cls, text: str) -> Schedule:
        """Parse a schedule from its JSON rows.

        Parameters
        ----------
        text : str
            JSON ``[[t_start, t_end, v_P, omega_P], ...]``.

        Returns
        -------
        Schedule

        Raises
        ------
        ScheduleError
            If ``text`` is not valid JSON or the rows are malformed.
        """
        return cls(cast("list[list[float]]", jsontext.loads(text, ScheduleError, "schedule")))   # checked by it
