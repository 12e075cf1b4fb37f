"""R's progress sigma_R, the sensor's signal that indexes the platform's plan (docs/model.md §6.7, §7.2;
issue 16's leftover): the pure law first, then the plan's speed bound, then the closed loop with the weld
speed changed on the sensor alone."""
import math

import numpy as np
import pytest

from weldcosim import contract, monolithic, results, scenario
from weldcosim.laws import placement, timing
from weldcosim.laws.platform_modes import PlatformInputs, undelayed
from weldcosim.laws.seam import Seam
from weldcosim.paths import SCENARIO_DIR

from conftest import SetAt

V = 0.0075
RHO = timing.RHO_SIGMA
ARCS_1MM = {"x0": 0.0, "y0": 0.0, "phi0": 0.0, "segments": [
    {"type": "line", "length": 0.08}, {"type": "arc", "radius": 0.001, "angle_deg": 90},
    {"type": "line", "length": 0.06}, {"type": "arc", "radius": 0.001, "angle_deg": -90},
    {"type": "line", "length": 0.06}]}


def _box():
    return scenario.load(SCENARIO_DIR / "box_standoff.toml").seam


def _seams():
    return {"box": _box(), "arcs_1mm": Seam(ARCS_1MM)}


def _sensed(seam, v, times, omega=timing.OMEGA_DWELL, settle=timing.DWELL_SETTLE):
    return np.array([timing.sensed(seam, 0.0, v, float(t), omega, settle) for t in times], dtype=float)


@pytest.mark.parametrize("name", ["box", "arcs_1mm"])
def test_progress_is_monotone_and_continuous_through_dwells(name):
    """sigma_R never decreases, moves by at most its rate per step (no jump), grows while R turns on the
    spot or round a 1 mm arc (where s_R barely moves), stands while R settles after a turn, and reaches the
    progress law's end; its rate is the finite difference of it away from the law's breaks."""
    seam = _seams()[name]
    law = seam.time_law(0.0, V, timing.OMEGA_DWELL, timing.DWELL_SETTLE)
    dt = 0.005
    t = np.arange(0.0, law.end_time + 1.0, dt)
    out = _sensed(seam, V, t)
    s, v_R, w_R, sig, rate = out[:, 3], out[:, 4], out[:, 5], out[:, 7], out[:, 8]
    d = np.diff(sig)
    assert d.min() >= 0.0
    assert np.all(d <= np.maximum(rate[:-1], rate[1:]) * dt * (1 + 1e-9) + 1e-12)       # continuous
    assert sig[-1] == pytest.approx(timing.progress_law(seam).end_time, abs=1e-12)
    turning = (v_R[:-1] == 0.0) & (w_R[:-1] != 0.0) & (v_R[1:] == 0.0) & (w_R[1:] != 0.0)
    full = turning & (np.abs(w_R[:-1]) == timing.OMEGA_DWELL) & (np.abs(w_R[1:]) == timing.OMEGA_DWELL)
    settling = (v_R[:-1] == 0.0) & (w_R[:-1] == 0.0) & (v_R[1:] == 0.0) & (w_R[1:] == 0.0) & (t[1:] < law.end_time)
    if name == "box":           # four turns and four settles on the spot, s_R still in both
        assert turning.sum() > 4 * 1000 and np.all(np.diff(s)[turning] == 0.0)
        assert full.sum() > 4 * 900          # at the full rate but in the ramps (docs/model.md §7.2)
        assert np.all(d[full] == pytest.approx(RHO * timing.OMEGA_DWELL * dt, rel=1e-9))
        assert settling.sum() > 4 * 300 and np.all(d[settling] == 0.0)
    else:                       # round a 1 mm arc R slows to 0.25 mm/s; sigma goes on at v_weld
        v_arc = timing.OMEGA_DWELL * 0.001      # but in the ramps into and out of the arcs
        slow = (np.abs(v_R[:-1] - v_arc) < 1e-12) & (np.abs(v_R[1:] - v_arc) < 1e-12)
        assert slow.sum() > 2 * 1000
        assert d[slow] == pytest.approx(V * dt, rel=1e-6)
    breaks = np.array(law.breaks())
    clean = np.array([not np.any((breaks > a - 1e-9) & (breaks < b + 1e-9)) for a, b in zip(t[:-1], t[1:])])
    # linear in t between breaks (in a ramp too): the mean of its ends
    assert d[clean] == pytest.approx(0.5 * (rate[:-1] + rate[1:])[clean] * dt, rel=1e-6, abs=1e-12)


@pytest.mark.parametrize("name", ["box", "arcs_1mm"])
def test_progress_does_not_depend_on_the_weld_speed(name):
    """The same place of R gives the same sigma_R at any v_weld: at half and twice the speed, sigma_R against
    R's arc length and heading is the same function, and at the default rates it moves at v_weld while R
    travels, slows or turns (RHO_SIGMA = v_weld/omega_dwell)."""
    seam = _seams()[name]
    law = seam.time_law(0.0, V, timing.OMEGA_DWELL, timing.DWELL_SETTLE)
    times = np.linspace(0.0, law.end_time, 2001)
    out = _sensed(seam, V, times)
    moving = out[:, 8] > 0.0
    full = np.array([law._unramped(law._T0 + t)[1] == 1.0 for t in times])      # not in a ramp (§7.2)
    assert np.all(out[moving, 8] <= V * (1 + 1e-9)) and (moving & full).sum() > 0.7 * moving.sum()
    assert out[moving & full, 8] == pytest.approx(V, rel=1e-9)
    for v in (0.5 * V, 2 * V):
        other = seam.time_law(0.0, v, timing.OMEGA_DWELL, timing.DWELL_SETTLE)
        for t, o in zip(times[::5], out[::5]):
            t_v = other.time_of(law.where(float(t)))         # when R is at the same place at speed v
            got = timing.sensed(seam, 0.0, v, t_v, timing.OMEGA_DWELL, timing.DWELL_SETTLE)
            assert got[:2] == pytest.approx(tuple(o[:2]), abs=1e-9)
            assert got[7] == pytest.approx(o[7], abs=1e-9), f"t = {t:.2f} s at {1e3 * v:g} mm/s"


@pytest.mark.parametrize("name", ["box", "arcs_1mm"])
def test_the_dwell_phase_is_where_r_dwells_and_the_reference_gives_where_it_travels(name):
    """progress() reads TimeLaw.dwelling and takes s_R for where R travels: the same as where(t)."""
    seam = _seams()[name]
    for omega, settle in ((timing.OMEGA_DWELL, timing.DWELL_SETTLE), (0.5, 0.0)):
        law = seam.time_law(0.0, V, omega, settle)
        ts = np.concatenate([np.linspace(-0.5, law.end_time + 1.0, 3001), law.breaks(),
                             np.nextafter(law.breaks(), -np.inf)])
        for t in map(float, ts):
            where, dwelling, ref = law.where(t), law.dwelling(t), seam.reference(0.0, V, t, omega, settle)
            assert (where == dwelling) if dwelling is not None else (where == (ref[3], None, 0.0)), t
            assert ref == seam.reference(0.0, V, t, omega, settle, law)
    assert seam.time_law(0.0, V).dwelling(1.0) is None or not seam.time_law(0.0, V).uniform


def test_a_retuned_sensor_keeps_its_progress_continuous():
    """v_weld set mid-run (timing.retuned re-anchors the sensor's time law where R is): sigma_R goes on
    from where it was, at the new rate, during travel and during a corner's turn."""
    seam = _box()
    c = seam.time_law(0.0, V, timing.OMEGA_DWELL, timing.DWELL_SETTLE).corners()[0]
    for t_c in (10.0, 0.5 * (c["dwell_start_s"] + c["turn_end_s"])):    # on the first side, in the first turn
        anchor = timing.retuned(seam, 0.0, timing.OMEGA_DWELL, timing.DWELL_SETTLE, (V, 0.0), 2 * V, t_c)
        before = timing.sensed(seam, 0.0, V, t_c, timing.OMEGA_DWELL, timing.DWELL_SETTLE)
        after = timing.sensed(seam, 0.0, 2 * V, t_c + anchor[1], timing.OMEGA_DWELL, timing.DWELL_SETTLE)
        assert after[7] == pytest.approx(before[7], abs=1e-12)
        later = timing.sensed(seam, 0.0, 2 * V, t_c + anchor[1] + 0.1, timing.OMEGA_DWELL, timing.DWELL_SETTLE)
        expected = (2 * V if t_c == 10.0 else RHO * timing.OMEGA_DWELL) * 0.1
        assert later[7] - after[7] == pytest.approx(expected, rel=1e-9)


def test_undelayed_moves_the_progress_on_by_its_rate():
    """Under Jacobi the platform reads sigma_R one step late: the present one is sigma_R + dsigma_R h
    (docs/model.md §8.9)."""
    u = PlatformInputs(0.9, 1.9, 0.01, -0.02, 0.003, 0.001, -1.0, 0.002, 0.1, 0.25, 0.0075)
    now = undelayed(u, 0.0, (0.003, 0.001), 0.01)
    assert now.sigma_R == 0.25 + 0.0075 * 0.01 and now.dsigma_R == 0.0075


STANDOFF_SEAMS = ("box_standoff", "corner_standoff", "turn_right_standoff", "zigzag_standoff")


def _plan(name):
    from weldcosim.scenario.wiring import role_parameters
    s = scenario.load(SCENARIO_DIR / f"{name}.toml")
    spec = contract.ROLES["platform_controller"]
    p = {**spec.defaults(), **role_parameters(s, "platform_controller")}
    return s, spec.check(p)["plan"]


@pytest.mark.parametrize("name", STANDOFF_SEAMS)
def test_the_planned_placement_moves_at_most_slope_max_per_metre_of_progress(name):
    """The speed bound by construction (docs/model.md §6.7): the world placement the plan gives, evaluated
    every 0.03 mm of progress between and at the samples, moves at most PLAN_SPEED_SHARE·v_turn_max /
    SIGMA_RATE = 2 metres per metre of sigma, so at most 15 mm/s (of v_turn_max = 20 mm/s) while dsigma_R/dt
    is its default 7.5 mm/s.
    By time (the plan before) box_standoff's averaged placement moved at up to 37 mm/s between the corners;
    by arc length zigzag_standoff's at 12 m/m (88 mm/s)."""
    s, tp = _plan(name)
    assert isinstance(tp, placement.ProgressPlan)
    sig = np.linspace(tp.s[0], tp.s[-1], 40001)
    pts = []
    for q in sig:
        g, r, *_ = tp.at(float(q))
        pts.append(placement._place(tp.pose(float(q))[:3], contract.L_3, g, r))
    slope = np.hypot(*np.diff(np.asarray(pts), axis=0).T) / np.diff(sig)
    v_turn_max = contract.ROLES["platform_controller"].defaults()["v_turn_max"]
    slope_max = placement.PLAN_SPEED_SHARE * v_turn_max / timing.SIGMA_RATE
    assert slope_max == pytest.approx(2.0)
    assert slope.max() <= slope_max * (1 + 1e-9), f"{name}: {slope.max():.3f} m/m"
    # the rate the plan is read at: dsigma_R <= v_weld at the default rates, so <= 15 mm/s
    ps = monolithic._params(s, "sensor")
    law = s.seam.time_law(ps["s_0"], ps["v_weld"], ps["omega_dwell"], ps["dwell_settle"])
    rate = _sensed(s.seam, ps["v_weld"], np.linspace(0.0, law.end_time, 2001), ps["omega_dwell"],
                   ps["dwell_settle"])[:, 8]
    assert rate.max() == pytest.approx(timing.SIGMA_RATE, rel=1e-12)
    assert rate.max() * slope_max <= 0.015 * (1 + 1e-12) < v_turn_max


@pytest.mark.parametrize("name", ["corner_standoff", "box_standoff"])
def test_the_platform_follows_a_weld_speed_set_on_the_sensor_only(fmu_dir, name):
    """v_weld doubled on the sensor alone at 10 s (a tunable set between steps; the platform controller has
    no copy of it): the run completes, theta_2 stays in [30, 150] deg and, after the start, within 15 deg of
    the theta_2 the plan asks for where R is (its sigma_R), and both wheels keep >= 30 mm off the whole seam
    on their side.

    Fails on main before this change, where the platform planned by time from its own copy of the
    sensor's time law: on box_standoff a wheel crossed the seam (-44 mm) and the platform stayed where R
    would have been; on corner_standoff theta_2 was 42.5 deg off the plan's where R was (measured with
    this test's criteria on main's FMUs)."""
    from weldcosim.master import Master
    s = scenario.load(SCENARIO_DIR / f"{name}.toml")
    stop = 120.0 if name == "box_standoff" else 50.0        # the box: 6.25 s of ramps (docs/model.md §7.2)
    res = Master(s.system(fmu_dir), s.step, fmi_c=True, output_interval=s.step, log=lambda *a: None).run(
        stop, manipulators=[SetAt("sensor", "v_weld", 2 * V, 10.0)])
    assert res.completed
    df = res.data
    t = df["time"].to_numpy()
    assert t[-1] == pytest.approx(stop)
    assert df["sensor.seam_end"].to_numpy()[-1]              # R reached the end at the new speed
    th2 = np.degrees(df["plant.theta_2"].to_numpy())
    assert 30.0 <= th2.min() and th2.max() <= 150.0, f"theta_2 {th2.min():.1f}..{th2.max():.1f} deg"
    _, tp = _plan(name)
    r = np.array([tp.at(float(q))[1] for q in df["sensor.sigma_R"].to_numpy()])
    planned = np.degrees(np.arccos((r * r - contract.L_1 ** 2 - contract.L_2 ** 2) / (2 * contract.L_1 * contract.L_2)))
    off = np.abs(th2 - planned)[t > 5.0].max()
    assert off <= 15.0, f"theta_2 {off:.1f} deg off the plan's where R is"
    clearance = min(results.seam_distance(w, s.seam, side="right")[0].min()
                    for w in results.wheel_contacts(df, s.robot["b"]))
    assert clearance >= 0.030, f"a wheel {1e3 * clearance:.1f} mm from the seam"
