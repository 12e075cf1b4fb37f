"""The laws under every coupling and practical step (docs/model.md §8.8, §8.9; issue 16 item 1).

Every shipped seam x {Gauss-Seidel, Jacobi} x {1, 10, 20, 50 ms} x {singularity_avoidance, seam_standoff},
run with the monolithic loop (bit-identical to the FMUs under either scheme:
tests/test_monolithic.py::test_cosimulation_equals_the_same_scheme_without_fmi and
::test_jacobi_cosimulation_equals_the_monolithic_jacobi_loop); a few FMU runs tie them together.
"""
import numpy as np
import pytest

from weldcosim import monolithic, results, scenario
from weldcosim.paths import SCENARIO_DIR

MM = 1e-3
# every shipped seam once: the Case 2 scenario of each (the *_standoff ones share their seams)
SEAMS = sorted({p.stem.removesuffix("_standoff") for p in SCENARIO_DIR.glob("*.toml")
                if not p.stem.startswith("paper_case1")})
# seams shipped only as *_standoff (tight turns, spirals, the platform on the left: docs/model.md §6.7): the
# Case 2 law is not made for them (it keeps |P J3| only; on the right U-turn it drives theta_2 to the
# singularity), so they run in seam_standoff alone, on their own side
STANDOFF_ONLY = {n for n in SEAMS if not (SCENARIO_DIR / f"{n}.toml").exists()}
MODES = ("singularity_avoidance", "seam_standoff")
SCHEMES = ("gauss-seidel", "jacobi")
STEPS = (0.001, 0.01, 0.02, 0.05)
# Case 2 keeps |P J3| only: on these seams its wheel runs over the seam (docs/model.md §6.4)
CASE2_CROSSES = {"circle", "turn_right", "box"}
# at a corner the reference stops and restarts inside a step: the torch overshoots, then lags, by up to
# ~2 v_weld H under Jacobi before k_1 takes it back (docs/model.md §7.2); from each dwell's start to
# DWELL_S after its end |R-E| may reach 0.4 mm (20 ms) or 1 mm (50 ms); the 0.2 / 0.5 mm hold elsewhere
DWELL_S = 2.0
# Case 2 on corner: the swing rule of docs/model.md §7.2 (omega_follow = 0.2 rad/s, which the 30/60/90 deg
# kinks need) brings a wheel to 28 mm of the seam after the fillet (38 mm without it)
CASE2_CLEARANCE = {"corner": 0.025}
FAST = {("turn_right", 0.01)}      # the fast subset: one seam with a fillet, both schemes and modes
# the runs other tests repeat (test_under_jacobi_the_paper_seam_tracks_as_under_gauss_seidel below, the dwell and
# corner tests of test_placement.py and test_corners.py, test_monolithic.py's whole runs): done once per session
SHARED = {("paper_case2", "singularity_avoidance", 0.01), ("paper_case2", "singularity_avoidance", 0.05),
          ("box", "seam_standoff", 0.01), ("box", "seam_standoff", 0.02), ("box", "seam_standoff", 0.05),
          ("corner", "singularity_avoidance", 0.01), ("corner", "singularity_avoidance", 0.05),
          ("polyline", "singularity_avoidance", 0.01), ("polyline", "singularity_avoidance", 0.05),
          ("s_curve", "singularity_avoidance", 0.01)}


def _run(name, mode, scheme, h, simulate):
    file = f"{name}_standoff.toml" if name in STANDOFF_ONLY else f"{name}.toml"
    s = scenario.load(SCENARIO_DIR / file).with_overrides(
        {"components.platform_controller.parameters.mode": mode, "run.scheme": scheme, "run.step": h,
         "run.output_interval": h})
    df = simulate(s, h, record_interval=h, scheme=scheme)
    t = df["time"].to_numpy()
    side = s.parameters("platform_controller").get("side", "right")
    clearance = min(results.seam_distance(w, s.seam, side=side)[0].min()
                    for w in results.wheel_contacts(df, s.robot["b"]))
    return s, t, df, results.tracking_distance(df), np.degrees(df["plant.theta_2"].to_numpy()), clearance


def _cases():
    for name in SEAMS:
        for h in STEPS:
            marks = () if (name, h) in FAST else (pytest.mark.slow,)
            for mode in (("seam_standoff",) if name in STANDOFF_ONLY else MODES):
                for scheme in SCHEMES:
                    yield pytest.param(name, mode, scheme, h, marks=marks, id=f"{name}-{mode}-{scheme}-{1e3 * h:g}ms")


@pytest.mark.parametrize("name,mode,scheme,h", list(_cases()))
def test_laws_hold_under_every_coupling_and_step(name, mode, scheme, h, monolithic_run):
    """Up to 20 ms: completed, max |R-E| after 10 s <= 0.2 mm, theta_2 in [30, 150] deg, the wheel commands
    stepping by at most 20 rad/s^2 * h (from rest, docs/model.md §6.6); seam_standoff also keeps both wheels
    >= 30 mm from the seam.  At 50 ms: completed, the same bands, |R-E| <= 0.5 mm (the verdict's tolerance)."""
    simulate = monolithic_run if (name, mode, h) in SHARED else monolithic.simulate
    s, t, df, d, th2, clearance = _run(name, mode, scheme, h, simulate)
    where = f"{name}, {mode}, {scheme}, H = {1e3 * h:g} ms"
    assert t[-1] == pytest.approx(s.stop, abs=h) and np.isfinite(d).all(), where
    limit = 0.2 if h <= 0.02 else 0.5
    late = t >= 10.0
    dwell = np.zeros_like(late)
    for c in s.time_law.corners():
        dwell |= (t >= c["dwell_start_s"]) & (t < c["dwell_end_s"] + DWELL_S)
    assert d[late & ~dwell].max() <= limit * MM, f"{where}: max |R-E| {d[late & ~dwell].max() / MM:.3f} mm"
    if dwell.any():
        assert d[dwell].max() <= 2.0 * limit * MM, f"{where}: max |R-E| at a corner {d[dwell].max() / MM:.3f} mm"
    assert 30.0 <= th2.min() and th2.max() <= 150.0, where
    w = df[["platform_controller.omega_rW", "platform_controller.omega_lW"]].to_numpy()
    # each step's own length: the last one ends on the stop and may be up to 1e-4 of a step longer (the master's rule)
    dt = np.diff(t, prepend=t[0] - h)[:, None]
    assert (np.abs(np.diff(np.vstack([np.zeros((1, 2)), w]), axis=0)) <= 20.0 * dt + 1e-9).all(), where
    if mode == "seam_standoff" or name not in CASE2_CROSSES:
        least = 0.030 if mode == "seam_standoff" else CASE2_CLEARANCE.get(name, 0.030)
        assert clearance >= least, f"{where}: a wheel {clearance / MM:.1f} mm from the seam"


@pytest.mark.slow
@pytest.mark.parametrize("name", ["turn_right_standoff", "zigzag_standoff"])
def test_the_fmus_under_jacobi_weld_a_standoff_seam(name, shipped_run):
    """The FMUs through the master's Jacobi at 10 ms: the whole seam, the weld verdict passes."""
    s = shipped_run(name, scheme="jacobi").summary
    assert s["completed"] and s["seam_end_reached"] and s["verdict"]["passed"], s["verdict"]["failed"]
    assert s["distance_R_E_after_10s_m"]["max"] <= 0.2 * MM
    assert min(v["min_m"] for v in s["wheel_clearance_to_seam"].values()) >= 0.030


@pytest.mark.parametrize("h", [0.01, 0.05])
def test_under_jacobi_the_paper_seam_tracks_as_under_gauss_seidel(h, monolithic_run):
    """docs/model.md §8.9 (changes read late): the paper seam's junctions lie on the sample grid and Jacobi
    reads each a step late; taken from the plan before, they leave max |R-E| after 10 s at the Gauss-Seidel
    figure (0.0705 mm, the lateral offset of §4.3) to 1 um (before: 0.073 / 0.089 mm at 10 / 50 ms)."""
    s = scenario.load(SCENARIO_DIR / "paper_case2.toml").with_overrides({"run.step": h, "run.output_interval": h})
    far = {}
    for scheme in SCHEMES:
        # the matrix's runs of paper_case2 (SHARED: the same tables)
        df = monolithic_run(s.with_overrides({"run.scheme": scheme}), h, record_interval=h, scheme=scheme)
        late = (df["time"].to_numpy() >= 10.0) & results.welding_rows(df)
        far[scheme] = results.tracking_distance(df)[late].max()
    assert far["jacobi"] == pytest.approx(far["gauss-seidel"], abs=1e-6)
    assert far["gauss-seidel"] == pytest.approx(0.0705 * MM, abs=0.001 * MM)
