"""Tests of weldcosim.laws.schedule (Case 1 platform law, paper Table 1)."""
import json
import math

import pytest

from weldcosim.laws.schedule import TABLE_1, Schedule, ScheduleError

# Table 1 of the paper (v_P m/s, omega_P rad/s), typed in independently
ROW_0 = (0.00659, 0.0)
ROW_1 = (0.01973, 0.0393)
ROW_2 = (0.0, -0.0262)
ROW_3 = (0.00413, 0.0)


@pytest.fixture
def table():
    return Schedule(TABLE_1)


@pytest.mark.parametrize("t,expected", [
    (0.0, ROW_0), (1e-9, ROW_0), (10.0, ROW_0), (19.9, ROW_0),
    (20.5, ROW_1), (40.0, ROW_1), (59.99, ROW_1),
    (60.01, ROW_2), (90.0, ROW_2), (119.5, ROW_2),
    (120.5, ROW_3), (130.0, ROW_3), (139.9, ROW_3),
])
def test_table_1_values_inside_rows(table, t, expected):
    assert table.at(t) == pytest.approx(expected, abs=0)


@pytest.mark.parametrize("t0,after", [(20.0, ROW_1), (60.0, ROW_2), (120.0, ROW_3)])
def test_command_applies_from_its_start_time(table, t0, after):
    assert table.at(t0) == after
    assert table.at(t0 - 1e-12) == after          # rounding in t must not delay the switch
    assert table.at(t0 + 1e-12) == after


@pytest.mark.parametrize("t0,before", [(20.0, ROW_0), (60.0, ROW_1), (120.0, ROW_2)])
def test_previous_command_holds_until_just_before_switch(table, t0, before):
    assert table.at(t0 - 1e-6) == before
    assert table.at(t0 - 0.01) == before


@pytest.mark.parametrize("t", [-100.0, -1.0, -1e-6, 140.0, 140.0 + 1e-12, 140.001, 1e6, math.inf])
def test_zero_outside_schedule(table, t):
    assert table.at(t) == (0.0, 0.0)


def test_table_1_net_heading_change_is_about_zero():
    # docs/model.md §10: +90 deg over 20-60 s, -90 deg over 60-120 s (rounded values)
    dt = 0.01
    turn = sum(Schedule(TABLE_1).at(k * dt)[1] * dt for k in range(int(150 / dt)))
    assert abs(turn) < 1e-3


def test_json_round_trip(table):
    back = Schedule.from_json(table.to_json())
    assert back.rows == table.rows
    assert json.loads(table.to_json()) == TABLE_1
    for t in (-1.0, 0.0, 19.99, 20.0, 59.0, 60.0, 119.0, 120.0, 139.0, 140.0):
        assert back.at(t) == table.at(t)


def test_custom_schedule_not_starting_at_zero():
    s = Schedule([[5.0, 7.0, 0.1, 0.2], [7.0, 8.0, -0.1, 0.0]])
    assert s.at(4.9) == (0.0, 0.0)
    assert s.at(5.0) == (0.1, 0.2)
    assert s.at(7.5) == (-0.1, 0.0)
    assert s.at(8.0) == (0.0, 0.0)


@pytest.mark.parametrize("rows,words", [
    ([[0, 20, 0.1, 0.0], [21, 30, 0.1, 0.0]], ["schedule[1]", "t_start"]),          # gap
    ([[0, 20, 0.1, 0.0], [10, 30, 0.1, 0.0]], ["schedule[1]", "t_start"]),          # overlap
    ([[0, 20, 0.1, 0.0], [20, 30, 0.1, 0.0], [31, 40, 0, 0]], ["schedule[2]"]),
    ([[0, 0, 0.1, 0.0]], ["schedule[0]", "t_end"]),
    ([[0, 20, 0.1, 0.0], [20, 10, 0.1, 0.0]], ["schedule[1]", "t_end"]),
    ([[0, 20, 0.1]], ["schedule[0]", "4"]),
    ([[0, 20, 0.1, 0.0], [20, 30, 0.1, 0.0, 1.0]], ["schedule[1]", "4"]),
    ([[0, 20, 0.1, 0.0], "row"], ["schedule[1]"]),
    ([[0, 20, float("nan"), 0.0]], ["schedule[0]", "finite"]),
    ([[0, float("inf"), 0.1, 0.0]], ["schedule[0]", "finite"]),
    ([[0, 20, "0.1", 0.0]], ["schedule[0]"]),
    ([[0, 20, True, 0.0]], ["schedule[0]"]),
    ([], ["schedule"]),
    ("0 20 0.1 0", ["schedule"]),
])
def test_malformed_schedules_raise_naming_the_row(rows, words):
    with pytest.raises(ScheduleError) as info:
        Schedule(rows)
    assert isinstance(info.value, ValueError)
    for w in words:
        assert w in str(info.value)


@pytest.mark.parametrize("text", ["[[0, 20, 0.1, 0.0]", "not json", "", None])
def test_from_json_invalid_json(text):
    with pytest.raises(ScheduleError, match="JSON"):
        Schedule.from_json(text)


def test_from_json_valid_json_bad_rows():
    with pytest.raises(ScheduleError, match=r"schedule\[1\]"):
        Schedule.from_json("[[0, 20, 0.1, 0.0], [25, 30, 0.1, 0.0]]")
    with pytest.raises(ScheduleError, match=r"schedule\[0\]"):
        Schedule.from_json("[[0, 20, NaN, 0.0]]")
