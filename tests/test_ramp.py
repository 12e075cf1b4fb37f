"""The ramp of the reference's time law (docs/model.md §7.2, the ramp): where the unramped law's v_R or
omega_R would jump, R's clock slows to a stop and speeds up again over RAMP_TIME, so v_R and omega_R are
continuous with bounded rates, R's path and its dwells are kept, and the change per macro step shrinks
with H.  The pure law first, then one closed loop at 50 ms under Jacobi."""
import math

import numpy as np
import pytest

from weldcosim import monolithic, scenario
from weldcosim.laws import timing
from weldcosim.laws.seam import PAPER_SEAM, Seam
from weldcosim.paths import SCENARIO_DIR

V = 0.0075
W = timing.OMEGA_DWELL
T_R = timing.RAMP_TIME
LINE = {"type": "line", "length": 0.05}
# a 90 deg corner, a 1 mm arc (slowed), a sharp junction of a 25 mm arc (v_weld/r = 0.3 rad/s, not slowed
# at omega_dwell = 0.35), a -45 deg corner: every kind of jump
SEAM = Seam({"x0": 0.0, "y0": 0.0, "phi0": 0.0, "segments": [
    LINE, {"type": "corner", "angle_deg": 90}, LINE, {"type": "arc", "radius": 0.001, "angle_deg": 90},
    LINE, {"type": "arc", "radius": 0.025, "angle_deg": -60}, LINE, {"type": "corner", "angle_deg": -45}, LINE]})


def _laws(omega=W, settle=timing.DWELL_SETTLE):
    return SEAM.time_law(0.0, V, omega, settle), SEAM.time_law(0.0, V, omega, settle, 0.0)


def _sampled(law, dt=1e-3):
    t = np.arange(0.0, law.end_time + 0.5, dt)
    return t, np.array([law.reference(float(x))[:6] for x in t])


@pytest.mark.parametrize("omega", [W, 0.35])
def test_the_ramped_rates_are_continuous_with_bounded_rate(omega):
    """On lines, arcs and corners the unramped rates are piecewise constant, so the ramped ones change at most
    by v_weld/RAMP_TIME and max|omega_R|/RAMP_TIME per second; the unramped law jumps (by up to v_weld and
    omega_dwell in one sample), which is what the ramp removes."""
    ramped, unramped = _laws(omega)
    dt = 1e-3
    _, r = _sampled(ramped, dt)
    _, u = _sampled(unramped, dt)
    w_max = max(omega, V / 0.025)
    end = int(ramped.end_time / dt)         # the samples before R reaches the seam end
    assert np.abs(np.diff(r[:end, 4])).max() <= V / T_R * dt * (1 + 1e-6)
    assert np.abs(np.diff(r[:end, 5])).max() <= w_max / T_R * dt * (1 + 1e-6)
    assert np.abs(np.diff(u[:, 4])).max() >= 0.9 * V and np.abs(np.diff(u[:, 5])).max() >= 0.9 * min(omega, w_max)
    # the rates are the derivatives of the path (trapezoid: exact where g is linear in t)
    ds, dphi = np.diff(r[:end, 3]) / dt, np.diff(r[:end, 2]) / dt
    assert np.abs(ds - 0.5 * (r[1:end, 4] + r[:end - 1, 4])).max() <= 1e-3 * V
    assert np.abs(dphi - 0.5 * (r[1:end, 5] + r[:end - 1, 5])).max() <= 1e-3 * w_max
    assert np.all(np.diff(r[:, 3]) >= 0.0) and r[-1, 3] == SEAM.length


def test_the_ramp_keeps_the_path_the_progress_and_the_uniform_law():
    """R(t) is the unramped law's R at the unramped time of the same place (where/time_of), to rounding; the
    progress sigma_R there is the same; a seam without jumps beyond the bound keeps s = s_0 + v_weld t bit for
    bit (the paper's), and ramp = 0 is the unramped law."""
    ramped, unramped = _laws()
    for t in np.linspace(0.0, ramped.end_time, 997):
        where = ramped.where(float(t))
        a = ramped.reference(float(t))
        b = unramped.reference(unramped.time_of(where))
        assert a[:4] == pytest.approx(b[:4], abs=1e-9)          # the seam's junction tolerance (1 nm)
        if b[3] != a[3]:
            continue    # R a hair (< 1 nm) before a dwell: the unramped law's rounding rule puts it in the dwell
        sa = timing.progress(ramped, float(t), a[3], a[4], a[5])[0]
        sb = timing.progress(unramped, unramped.time_of(where), b[3], b[4], b[5])[0]
        assert sa == pytest.approx(sb, abs=1e-9)
    paper = Seam(PAPER_SEAM)
    assert paper.time_law(0.0, V).uniform and paper.time_law(0.0, V, W, timing.DWELL_SETTLE, 0.0).uniform
    zigzag = scenario.load(SCENARIO_DIR / "zigzag.toml").seam      # 0.25 rad/s jumps: ramped
    assert not zigzag.time_law(0.0, V).uniform and zigzag.time_law(0.0, V, W, timing.DWELL_SETTLE, 0.0).uniform
    assert timing.progress_law(SEAM).ramp == 0.0


def test_each_corner_dwells_its_turn_and_settle_plus_two_ramps():
    """R stands from dwell_start_s to dwell_end_s: the turn |A|/omega_dwell + RAMP_TIME (a half ramp at each
    end), the settle dwell_settle + RAMP_TIME; each ramped jump adds RAMP_TIME to the law (all phases here last
    more than RAMP_TIME; R reaches the seam end at v_weld, not ramped), and R moves just outside the dwell."""
    ramped, unramped = _laws()
    jumps = len(ramped._jumps())
    assert jumps == 2 * 3 + 2 + 2               # two corners (start, turn end, restart), two arcs' ends
    assert ramped.end_time == pytest.approx(unramped.end_time + jumps * T_R, abs=1e-9)
    assert ramped.reference(ramped.end_time - 1e-6)[4] == V     # the seam end is not ramped
    for c, u in zip(ramped.corners(), unramped.corners()):
        a = math.radians(abs(c["angle_deg"]))
        assert c["turn_end_s"] - c["dwell_start_s"] == pytest.approx(a / W + T_R, abs=1e-9)
        assert c["dwell_end_s"] - c["turn_end_s"] == pytest.approx(timing.DWELL_SETTLE + T_R, abs=1e-9)
        assert (c["s_m"], c["angle_deg"]) == (u["s_m"], u["angle_deg"])
        for t in np.linspace(c["dwell_start_s"], c["dwell_end_s"], 101):
            r = ramped.reference(float(t))
            assert r[4] == 0.0 and r[3] == c["s_m"]
        assert ramped.reference(c["dwell_start_s"] - 0.01)[4] > 0.0 < ramped.reference(c["dwell_end_s"] + 0.01)[4]
        # the heading turns by the whole angle, at most at omega_dwell
        mid = ramped.reference(0.5 * (c["dwell_start_s"] + c["turn_end_s"]))
        assert abs(mid[5]) == pytest.approx(W)
        phi0, phi1 = ramped.reference(c["dwell_start_s"])[2], ramped.reference(c["turn_end_s"])[2]
        assert phi1 - phi0 == pytest.approx(math.radians(c["angle_deg"]), abs=1e-12)


def test_a_phase_shorter_than_the_ramp_takes_two_half_ramps():
    """A 5 deg corner turns in 0.35 s < RAMP_TIME: the clock's rate peaks at sqrt(D/RAMP_TIME) and the turn
    takes 2·sqrt(RAMP_TIME·D), still continuous and within the rate bound."""
    s = Seam({"x0": 0.0, "y0": 0.0, "phi0": 0.0, "segments": [LINE, {"type": "corner", "angle_deg": 5}, LINE]})
    law = s.time_law(0.0, V, W, 0.0)
    d = math.radians(5) / W
    assert d < T_R
    c = law.corners()[0]
    assert c["turn_end_s"] - c["dwell_start_s"] == pytest.approx(2.0 * math.sqrt(T_R * d), abs=1e-9)
    peak = law.reference(0.5 * (c["dwell_start_s"] + c["turn_end_s"]))[5]
    assert peak == pytest.approx(W * math.sqrt(d / T_R), rel=1e-9)
    _, r = _sampled(law)
    assert np.abs(np.diff(r[:, 5])).max() <= W / T_R * 1e-3 * (1 + 1e-6)


def test_a_weld_speed_set_in_a_ramp_goes_on_from_where_r_is():
    """retuned/reanchor (docs/model.md §7.2) through the ramps: R's place is continuous at the change."""
    law = SEAM.time_law(0.0, V)
    for t_c in np.linspace(0.5, law.end_time - 0.5, 89):
        v_new, shift = timing.retuned(SEAM, 0.0, W, timing.DWELL_SETTLE, (V, 0.0), 2.0 * V, float(t_c))
        before = SEAM.reference(0.0, V, float(t_c))
        after = SEAM.reference(0.0, v_new, float(t_c) + shift)
        assert after[:4] == pytest.approx(before[:4], abs=1e-9)


@pytest.mark.parametrize("name", ["polyline", "corner"])
def test_at_50_ms_under_jacobi_a_corner_seam_keeps_position_and_torch_angle(name, monolithic_run):
    """Issue 16: at H = 50 ms under Jacobi |R-E| reached 0.69 mm at the polyline's dwells and the torch angle
    1.67 deg on corner's fillets.  With the ramp the lag of a change read late, 2·dv·H per step, is
    2·(v_weld/RAMP_TIME)·H² = 0.075 mm; the torch angle keeps the sensor's pairing of phi_R now with phi_E a
    step before (omega_R·H, 0.72 deg on a 0.25 rad/s fillet) plus 2·(omega_dwell/RAMP_TIME)·H²."""
    h = 0.05
    s = scenario.load(SCENARIO_DIR / f"{name}.toml").with_overrides({"run.scheme": "jacobi", "run.step": h})
    df = monolithic_run(s, h, scheme="jacobi", record_interval=h)      # the coupling matrix's run too
    t = df["time"].to_numpy()
    late = t > 10.0
    assert t[-1] == pytest.approx(s.stop, abs=h)
    d = np.hypot(df["plant.x_E"] - df["sensor.x_R"], df["plant.y_E"] - df["sensor.y_R"]).to_numpy()
    assert d[late].max() <= 2.0 * (V / T_R) * h * h * 1.05
    ps = s.parameters("sensor")
    phi_R = np.array([s.seam.reference(ps["s_0"], ps["v_weld"], x, ps["omega_dwell"], ps["dwell_settle"])[2]
                      for x in t])
    paired = np.abs(np.r_[0.0, np.diff(phi_R)])         # phi_R(t_k) - phi_R(t_k-1): what e_3 adds under Jacobi
    e3 = np.abs(df["sensor.e_3"].to_numpy())
    assert np.all(e3[late] <= paired[late] + 2.0 * (W / T_R) * h * h + 1e-4)
    assert np.degrees(e3[late]).max() <= 0.9         # the verdict's 1 deg (measured 0.344 / 0.855 deg)
