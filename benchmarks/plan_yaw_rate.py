"""The yaw rate a seam_standoff plan asks of the platform, against its limit omega_P_max (issue 16 item 4;
docs/model.md §6.7, §6.8).  Plans only, no closed loop.

The plan's heading in the world is phi_P(sigma) = phi_R(sigma) + psi(sigma): R's heading at the plan's
coordinate (``ProgressPlan.pose``, or the seam's tangent for a plan by arc length) turned by the plan's offset,
which ``standoff.planned_twist`` feeds forward (omega_R + dpsi/dsigma dsigma_R).  The platform is asked
|dphi_P/dsigma| times the progress rate, at most SIGMA_RATE (7.5 mm/s) at the default rates
(``timing.progress``: max(v_R, RHO_SIGMA |omega_R|)).  Printed per seam [rad/s and deg]:

* peak: the largest rate sample to sample;  window: the largest mean over ``--window`` of progress;
* lag: how far behind phi_P a platform falls that turns at most share·omega_P_max, followed from the
  plan's start (F += clamp(phi_P - F, ± share·omega_P_max/SIGMA_RATE · dsigma)), at share 1 and 0.75;
  axis lag: the same with phi_P taken modulo pi (the platform may back up instead of turning about);
* over: seconds (at SIGMA_RATE) the axis lag at share 1 exceeds 20 deg.

    python benchmarks/plan_yaw_rate.py [--unseen] [--window 0.015]
"""
from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from weldcosim import contract, scenario  # noqa: E402
from weldcosim.laws import placement  # noqa: E402
from weldcosim.laws.parameters import ParameterError, check_platform_controller  # noqa: E402
from weldcosim.laws.seam import Seam  # noqa: E402
from weldcosim.laws.timing import SIGMA_RATE  # noqa: E402

import unseen_seams  # noqa: E402  (the benchmark next to this one: the unseen seams)


def world_heading(p: placement.Plan, seam: Seam) -> list[float]:
    """The plan's heading phi_R + psi in the world at its samples, continuous [rad]."""
    phi_r = ([p.pose(s)[2] for s in p.s] if isinstance(p, placement.ProgressPlan) else
             [seam.at(s)[2] for s in p.s])
    h: list[float] = []
    for f, q in zip(phi_r, p.psi):
        a = f + q
        h.append(a + 2.0 * math.pi * round((h[-1] - a) / (2.0 * math.pi)) if h else a)
    return h


def slopes(s: list, h: list, window: float) -> tuple[float, float, float]:
    """The largest |dh/ds| sample to sample, the largest mean over ``window`` [rad/m], and where [m]."""
    n = len(s)
    peak = max((abs(h[k + 1] - h[k]) / (s[k + 1] - s[k]) for k in range(n - 1)), default=0.0)
    mean, at, j = 0.0, s[0], 0
    for i in range(n):
        while j < n - 1 and s[j] - s[i] < window:
            j += 1
        if j == i or s[j] - s[i] < window:
            break
        v = abs(h[j] - h[i]) / (s[j] - s[i])
        if v > mean:
            mean, at = v, 0.5 * (s[i] + s[j])
    return peak, mean, at


def lag(s: list, h: list, turn_max: float, mod: float = 2.0 * math.pi) -> tuple[float, float, float]:
    """How far behind h (modulo ``mod``) a follower turning at most turn_max [rad/m] falls: the largest lag
    [rad], where [m], and the length of coordinate over which it exceeds 20 deg [m]."""
    f, worst, at, over = h[0], 0.0, s[0], 0.0
    for k in range(1, len(s)):
        hk = h[k] + mod * round((f - h[k]) / mod)
        room = turn_max * (s[k] - s[k - 1])
        f += max(-room, min(room, hk - f))
        d = abs(hk - f)
        if d > worst:
            worst, at = d, s[k]
        if d > math.radians(20.0):
            over += s[k] - s[k - 1]
    return worst, at, over


def measure(p: dict, window: float) -> str:
    """One row's figures, or the refusal."""
    try:
        plan = check_platform_controller(p)["plan"]
    except ParameterError as exc:
        return "refused: ..." + str(exc)[-80:]
    h = world_heading(plan, Seam.from_json(p["seam"]))
    peak, mean, at = slopes(plan.s, h, window)
    lim = p["omega_P_max"] / SIGMA_RATE
    l1, l1_at, _ = lag(plan.s, h, lim)
    l75 = lag(plan.s, h, 0.75 * lim)[0]
    la, la_at, over = lag(plan.s, h, lim, math.pi)
    return (f"{peak * SIGMA_RATE:6.3f} {mean * SIGMA_RATE:6.3f} {at:6.3f} {math.degrees(l1):6.1f} {l1_at:6.3f} "
            f"{math.degrees(l75):6.1f} {math.degrees(la):6.1f} {la_at:6.3f} {over / SIGMA_RATE:5.1f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--unseen", action="store_true", help="also the unseen seams: box seeds 1-9, the others 1-3")
    ap.add_argument("--window", type=float, default=0.015, help="progress window of the mean rate [m] "
                    "(0.015: 2 s = 1/k_phi at SIGMA_RATE)")
    a = ap.parse_args(argv)
    defaults = {v.name: v.start for v in contract.ROLES["platform_controller"].by_causality("parameter")}
    rows = []
    for path in sorted((ROOT / "scenarios").glob("*.toml")):
        p = {**defaults, **scenario.load(path).parameters("platform_controller")}
        if p["mode"] == "seam_standoff":
            rows.append((path.stem, p["side"], p["omega_P_max"], measure(p, a.window)))
    if a.unseen:
        U = unseen_seams
        with tempfile.TemporaryDirectory() as tmp:
            for seed in range(1, 10):
                for case in U.generate(seed, U.CLASSES if seed <= 3 else ("box",)):
                    path = U.write_case(case, "seam_standoff", Path(tmp))
                    try:
                        p = {**defaults, **scenario.load(path).parameters("platform_controller")}
                    except Exception as exc:        # the loader refuses it (its checks, the placement's among them)
                        rows.append((case.name, case.side, defaults["omega_P_max"], "refused: ..." + str(exc)[-80:]))
                        continue
                    rows.append((case.name, case.side, p["omega_P_max"], measure(p, a.window)))
    print(f"progress rate at most {SIGMA_RATE * 1e3:.2f} mm/s; window {a.window * 1e3:g} mm of progress")
    print(f"{'seam':26s} {'side':5s} {'limit':>5s} {'peak':>6s} {'window':>6s} {'at':>6s} {'lag':>6s} {'at':>6s} "
          f"{'lag.75':>6s} {'axis':>6s} {'at':>6s} {'over':>5s}")
    print(f"{'':26s} {'':5s} {'rad/s':>5s} {'rad/s':>6s} {'rad/s':>6s} {'m':>6s} {'deg':>6s} {'m':>6s} "
          f"{'deg':>6s} {'deg':>6s} {'m':>6s} {'s':>5s}")
    for name, side, limit, figures in rows:
        print(f"{name:26s} {side:5s} {limit:5.2f} {figures}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
