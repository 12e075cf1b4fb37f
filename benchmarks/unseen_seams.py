#!/usr/bin/env python3
"""Issue 16's acceptance on seams the project has never seen: a seeded family of seams of its classes.

    python benchmarks/unseen_seams.py [--seed N] [--classes uturn,spiral,...] [--modes ...] [--steps 10,20,50]
                                      [--schemes gauss-seidel,jacobi] [--quick] [--no-confirm] [--jobs 1]
                                      [--fmu-dir DIR] [--out DIR] [--json FILE]

Each seam is drawn from its class with a seeded generator (random start pose, sizes, angles, turn
directions and platform side), written as a scenario file (and its CSV, for the CSV classes) into
``--out`` (default: a temporary directory), and run through the fast path of
``benchmarks/acceptance_table.py`` (:func:`acceptance_table.measure_scenario`) in ``seam_standoff``
and, where its pre-run check accepts the seam, ``singularity_avoidance`` (Case 2); where the check
refuses it, ``weldcosim validate`` must exit 2 naming the seam position and the wheel and suggesting
a mode or side (and the refused run is run once anyway, to confirm it fails); a seam_standoff refused by
its placement check is run on the side its message suggests. Under each scheme at each H. One Markdown row per cell on stdout; the last column
says which acceptance criterion fails (:func:`judge`): at H <= 20 ms the tolerances below, at 50 ms
only that the run completes. Figures are deterministic; wall times (stderr) are not. Asserts nothing.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import platform
import random
import re
import resource
import sys
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import acceptance_table  # noqa: E402  (the benchmark next to this one: its fast path and summary reading)

from weldcosim import scenario  # noqa: E402
from weldcosim.assembly import build_shipped  # noqa: E402
from weldcosim.cli import main as cli_main  # noqa: E402
from weldcosim.safeio import write_text  # noqa: E402

CLASSES = ("uturn", "spiral", "sbend", "box", "polyline", "polyline_csv", "fillet", "wave", "measured")
MODES = ("seam_standoff", "singularity_avoidance")
SCHEMES = acceptance_table.SCHEMES
STEPS_MS = (10.0, 20.0, 50.0)
TOLERANCE_STEP_MAX = 0.020      # s: up to this H the tolerances hold; beyond, the run must only complete
R_E_MAX = 0.0005                # m: |R-E| after 10 s (the verdict's tracking_error_max_m)
E3_MAX_DEG = 1.0                # deg: |e_3| after 10 s (the verdict's torch_angle_error_max_deg)
THETA_2_BAND = (30.0, 150.0)    # deg
CLEARANCE_MIN = 0.030           # m: both wheels on the platform's side of the whole seam
LATERAL_MAX = 0.00015           # m: |e_2| after the start on corner seams (issue 16, item 3)
LEFT_START = [0.10, -0.20]      # torch in the platform frame with the platform on the left (left_standoff)
LEFT_STANDOFF = 0.20            # m: the left standoff the arm reaches (docs/scenarios.md, Platform modes)


@dataclass
class Case:
    """One generated seam: its ``[seam]`` table, the platform's side, and the files it reads."""
    name: str
    cls: str
    seam: dict
    side: str = "right"
    files: dict[str, str] = field(default_factory=dict)
    corners: bool = False
    note: str = ""
    measured_corners: int | None = None     # the corners drawn into a measured CSV (the fit should find them)
    platform: dict = field(default_factory=dict)   # platform controller parameters besides mode, side, standoff


# ---------------------------------------------------------------------------------------------- seams
def _start(rng: random.Random) -> dict:
    return {"x0": round(rng.uniform(-0.3, 0.3), 4), "y0": round(rng.uniform(-0.3, 0.3), 4),
            "phi0_deg": round(rng.uniform(-180.0, 180.0), 2)}


def _line(length: float) -> dict:
    return {"type": "line", "length": round(length, 4)}


def _arc(radius: float, angle_deg: float) -> dict:
    return {"type": "arc", "radius": round(radius, 5), "angle_deg": round(angle_deg, 3)}


def _side(rng: random.Random) -> str:
    return rng.choice(("right", "left"))


def uturns(rng: random.Random) -> list[Case]:
    """U-turns of R 0.3 m toward and away from the platform's side, the platform right and left."""
    out = []
    for side in ("right", "left"):
        for toward in (True, False):
            turn = -1.0 if (side == "right") == toward else 1.0         # toward: the turn is to the platform
            seg = [_line(rng.uniform(0.02, 0.05)), _arc(0.30, 180.0 * turn), _line(rng.uniform(0.02, 0.05))]
            out.append(Case(f"uturn_{'toward' if toward else 'away'}_{side}", "uturn",
                            {**_start(rng), "segments": seg}, side,
                            note=f"R 0.3 m, 180 deg {'toward' if toward else 'away from'} the platform"))
    return out


def spirals(rng: random.Random) -> list[Case]:
    """Clothoid spirals down to R 0.1 m, shrinking and growing, turning left and right."""
    out = []
    for shrink in (True, False):
        for turn in (1.0, -1.0):
            k_far = 1.0 / rng.uniform(0.3, 0.5)
            k = (k_far, 10.0) if shrink else (10.0, k_far)
            seg = [_line(rng.uniform(0.03, 0.08)),
                   {"type": "clothoid", "length": round(rng.uniform(0.30, 0.40), 4),
                    "kappa_start": round(turn * k[0], 4), "kappa_end": round(turn * k[1], 4)}]
            side = _side(rng)
            toward = (turn < 0) == (side == "right")
            out.append(Case(f"spiral_{'shrink' if shrink else 'grow'}_{'left' if turn > 0 else 'right'}",
                            "spiral", {**_start(rng), "segments": seg}, side,
                            note=f"R {1 / k[0]:.2f} -> {1 / k[1]:.2f} m, {'toward' if toward else 'away from'} "
                                 f"the platform"))
    return out


def sbends(rng: random.Random) -> list[Case]:
    """S-bends of R 0.15 m: two arcs of opposite turn."""
    a1, a2 = rng.uniform(60.0, 95.0), rng.uniform(60.0, 85.0)
    turn = rng.choice((1.0, -1.0))
    seg = [_line(rng.uniform(0.02, 0.04)), _arc(0.15, turn * a1), _arc(0.15, -turn * a2),
           _line(rng.uniform(0.02, 0.04))]
    return [Case("sbend", "sbend", {**_start(rng), "segments": seg}, _side(rng),
                 note=f"R 0.15 m, {turn * a1:+.0f} / {-turn * a2:+.0f} deg")]


def _rotate(points: list[tuple[float, float]], x0: float, y0: float, phi: float) -> list[list[float]]:
    c, s = math.cos(phi), math.sin(phi)
    return [[round(x0 + c * x - s * y, 5), round(y0 + s * x + c * y, 5)] for x, y in points]


def boxes(rng: random.Random) -> list[Case]:
    """Rectangle perimeters with four sharp 90 deg corners, the platform outside (left turns: right side)."""
    w, h = rng.uniform(0.08, 0.14), rng.uniform(0.05, 0.10)
    side = _side(rng)
    ccw = side == "right"           # the platform outside the box
    pts = [(w / 2, 0.0), (w, 0.0), (w, h), (0.0, h), (0.0, 0.0), (w / 2 - 0.01, 0.0)]
    if not ccw:
        pts = [(x, -y) for x, y in pts]
    st = _start(rng)
    return [Case("box", "box", {"points": _rotate(pts, st["x0"], st["y0"], math.radians(st["phi0_deg"]))}, side,
                 corners=True, note=f"{1e3 * w:.0f} x {1e3 * h:.0f} mm, {'left' if ccw else 'right'} turns")]


def _kinked(rng: random.Random) -> tuple[list[tuple[float, float]], list[float]]:
    """A polyline of 4-6 straights joined by kinks of 10-90 deg, heading within +-150 deg, not near itself."""
    while True:
        n = rng.randint(4, 6)
        lengths = [rng.uniform(0.05, 0.09) for _ in range(n)]
        if sum(lengths) > 0.45:
            continue
        kinks = [rng.choice((1.0, -1.0)) * rng.uniform(10.0, 90.0) for _ in range(n - 1)]
        heading, x, y, pts = 0.0, 0.0, 0.0, [(0.0, 0.0)]
        headings = [0.0]
        for i, ln in enumerate(lengths):
            if i:
                heading += math.radians(kinks[i - 1])
                headings.append(heading)
            x, y = x + ln * math.cos(heading), y + ln * math.sin(heading)
            pts.append((x, y))
        if max(abs(a) for a in headings) > math.radians(150.0):
            continue
        # vertices two or more apart stay 0.06 m apart: the polyline does not fold back on itself
        if all(math.dist(pts[i], pts[j]) > 0.06 for i in range(len(pts)) for j in range(i + 2, len(pts))):
            return pts, kinks


def polylines(rng: random.Random) -> list[Case]:
    """A polyline with random kinks, inline (``points``)."""
    pts, kinks = _kinked(rng)
    st = _start(rng)
    return [Case("polyline", "polyline", {"points": _rotate(pts, st["x0"], st["y0"], math.radians(st["phi0_deg"]))},
                 _side(rng), corners=True, note="kinks " + ", ".join(f"{k:+.0f}" for k in kinks) + " deg")]


def polyline_csvs(rng: random.Random) -> list[Case]:
    """A polyline with random kinks, from a CSV of vertices in mm (``polyline``)."""
    pts, kinks = _kinked(rng)
    st = _start(rng)
    xy = _rotate(pts, st["x0"], st["y0"], math.radians(st["phi0_deg"]))
    text = "x,y\n" + "".join(f"{1e3 * x:.3f},{1e3 * y:.3f}\n" for x, y in xy)
    return [Case("polyline_csv", "polyline_csv", {"polyline": "seams/polyline_csv.csv", "unit": "mm"}, _side(rng),
                 {"seams/polyline_csv.csv": text}, corners=True,
                 note="kinks " + ", ".join(f"{k:+.0f}" for k in kinks) + " deg")]


def fillets(rng: random.Random) -> list[Case]:
    """A corner rounded to 1 mm and one to 5 mm, 30-120 deg, between two lines."""
    out = []
    for radius in (0.001, 0.005):
        angle = rng.choice((1.0, -1.0)) * rng.uniform(30.0, 120.0)
        seg = [_line(rng.uniform(0.10, 0.18)), _arc(radius, angle), _line(rng.uniform(0.10, 0.18))]
        out.append(Case(f"arc_{1e3 * radius:g}mm", "fillet", {**_start(rng), "segments": seg}, _side(rng),
                        corners=True, note=f"{angle:+.0f} deg"))
    return out


def waves(rng: random.Random) -> list[Case]:
    """A wave: arcs of alternating turn, R 0.2-0.5 m, half a bend first and last."""
    r, a = rng.uniform(0.2, 0.5), rng.uniform(25.0, 45.0)
    turn = rng.choice((1.0, -1.0))
    seg = [_line(0.03), _arc(r, turn * a / 2)]
    n = 2
    while sum(math.radians(abs(g["angle_deg"])) * g["radius"] for g in seg[1:]) + r * math.radians(a) * 1.5 < 0.42:
        seg.append(_arc(r, (-1.0) ** (n - 1) * turn * a))
        n += 1
    seg.append(_arc(r, (-1.0) ** (n - 1) * turn * a / 2))
    return [Case("wave", "wave", {**_start(rng), "segments": seg}, _side(rng), note=f"R {r:.2f} m, {a:.0f} deg")]


def measureds(rng: random.Random) -> list[Case]:
    """A measured-style CSV (mm): a line, a sharp corner, an arc, a corner, a line; 0.05 mm noise."""
    a1 = rng.choice((1.0, -1.0)) * rng.uniform(30.0, 80.0)
    a2 = rng.choice((1.0, -1.0)) * rng.uniform(30.0, 80.0)
    r, arc = rng.uniform(0.2, 0.4), rng.choice((1.0, -1.0)) * rng.uniform(15.0, 30.0)
    spacing, sigma = rng.uniform(0.004, 0.007), 0.00005
    path = [("line", rng.uniform(0.08, 0.12)), ("corner", a1), ("arc", r, arc), ("corner", a2),
            ("line", rng.uniform(0.08, 0.12))]
    st = _start(rng)
    x, y, heading = st["x0"], st["y0"], math.radians(st["phi0_deg"])
    pts, carry = [(x, y)], 0.0
    for piece in path:
        if piece[0] == "corner":
            heading += math.radians(piece[1])
            continue
        length = piece[1] if piece[0] == "line" else piece[1] * math.radians(abs(piece[2]))
        kappa = 0.0 if piece[0] == "line" else math.copysign(1.0 / piece[1], piece[2])
        s = spacing - carry
        while s <= length + 1e-12:
            if kappa == 0.0:
                px, py = x + s * math.cos(heading), y + s * math.sin(heading)
            else:
                px = x + (math.sin(heading + kappa * s) - math.sin(heading)) / kappa
                py = y - (math.cos(heading + kappa * s) - math.cos(heading)) / kappa
            pts.append((px, py))
            s += spacing
        carry = length - (s - spacing)
        if kappa == 0.0:
            x, y = x + length * math.cos(heading), y + length * math.sin(heading)
        else:
            x = x + (math.sin(heading + kappa * length) - math.sin(heading)) / kappa
            y = y - (math.cos(heading + kappa * length) - math.cos(heading)) / kappa
            heading += kappa * length
    text = "x,y\n" + "".join(f"{1e3 * (px + rng.gauss(0.0, sigma)):.4f},{1e3 * (py + rng.gauss(0.0, sigma)):.4f}\n"
                             for px, py in pts)
    return [Case("measured", "measured", {"csv": "seams/measured.csv", "unit": "mm"}, _side(rng),
                 {"seams/measured.csv": text}, corners=True, measured_corners=2,
                 note=f"corners {a1:+.0f}, {a2:+.0f} deg, arc R {r:.2f} m {arc:+.0f} deg; {len(pts)} points "
                      f"{1e3 * spacing:.1f} mm apart, noise 0.05 mm")]


GENERATORS = {"uturn": uturns, "spiral": spirals, "sbend": sbends, "box": boxes, "polyline": polylines,
              "polyline_csv": polyline_csvs, "fillet": fillets, "wave": waves, "measured": measureds}


def generate(seed: int, classes: tuple[str, ...] = CLASSES) -> list[Case]:
    """The seams of ``classes`` drawn with ``seed`` (each class from its own stream: adding one keeps the rest)."""
    out = []
    for cls in classes:
        rng = random.Random(f"{seed}:{cls}")
        for c in GENERATORS[cls](rng):
            c.name = f"s{seed}_{c.name}"
            out.append(c)
    return out


# ------------------------------------------------------------------------------------------ scenarios
def _toml(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return "{ " + ", ".join(f"{k} = {_toml(x)}" for k, x in v.items()) + " }"


def scenario_text(case: Case, mode: str) -> str:
    """The scenario file of ``case`` in platform ``mode`` (the start on the seam, the platform on its side)."""
    lines = [f'name = "{case.name}_{mode}"', f'description = {json.dumps(f"{case.cls}: {case.note}")}', "",
             "[seam]"] + [f"{k} = {_toml(v)}" for k, v in case.seam.items()] + ["", "[start.on_seam]"]
    if case.side == "left":
        lines.append(f"torch_in_platform = {_toml(LEFT_START)}")
    lines += ["", "[components.platform_controller.parameters]", f'mode = "{mode}"']
    if case.side == "left":
        lines += ['side = "left"', f"standoff = {LEFT_STANDOFF}"]
    lines += [f"{k} = {_toml(v)}" for k, v in case.platform.items()]
    return "\n".join(lines) + "\n"


def write_case(case: Case, mode: str, out: Path) -> Path:
    """Write the scenario file (and the files it reads) into ``out``; its path."""
    for rel, text in case.files.items():
        (out / rel).parent.mkdir(parents=True, exist_ok=True)
        write_text(out / rel, text)
    path = out / f"{case.name}_{mode}.toml"
    write_text(path, scenario_text(case, mode))
    return path


def settings(scheme: str, h: float) -> dict:
    return {"run.step": h, "run.scheme": scheme, "run.output_interval": h}


def refusal(path: Path, scheme: str, h: float) -> dict:
    """``weldcosim validate`` on a refused scenario: its exit status, message, and what the message lacks."""
    err = io.StringIO()
    argv = ["validate", str(path)] + [a for k, v in settings(scheme, h).items() for a in ("--set", f"{k}={v}")]
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        status = cli_main(argv)
    msg = err.getvalue()
    lacks = [what for what, ok in (("exit 2", status == 2), ("seam position", "s = " in msg and "x = " in msg),
                                   ("wheel", "wheel" in msg),
                                   ("a mode or side", "seam_standoff" in msg or 'side = "' in msg
                                    or "no seam_standoff placement" in msg or "no side" in msg))
             if not ok]
    return {"status": status, "message": " ".join(msg.split()), "lacks": lacks}


SUGGESTED = re.compile(r'side = "(right|left)" with standoff = ([0-9.]+)')
FASTER = re.compile(r"v_turn_max = ([0-9.]+) m/s works on this side")


def run_cell(case: Case, mode: str, scheme: str, h: float, out: str, fmu_dir: str | None,
             confirm: bool = False) -> list[dict]:
    """One cell: load (or see it refused), run, measure, judge; its rows.

    A refused seam_standoff whose message suggests the other side, or a faster ``v_turn_max`` on this side,
    is run so too (a row of its own, mode ``seam_standoff (suggested)``). With ``confirm``, a refused Case 2 run is also run as a
    demonstration (``quality.expect = "fail"``): ``confirmed`` lists what its run fails (empty: the
    check refused a run that passes).
    """
    path = write_case(case, mode, Path(out))
    base = {"seam": case.name, "cls": case.cls, "side": case.side, "mode": mode, "scheme": scheme, "step_s": h,
            "corners": case.corners, "note": case.note}
    try:
        s = scenario.load(path).with_overrides(settings(scheme, h))
    except scenario.ScenarioError:
        r = refusal(path, scheme, h)
        row = {**base, "refused": True, "refusal": r, "failures": judge_refusal(mode, r)}
        rows = [row]
        hint, faster = SUGGESTED.search(r["message"]), FASTER.search(r["message"])
        if mode == "seam_standoff" and (hint or faster):
            other = (replace(case, side=hint[1], name=f"{case.name}_{hint[1]}") if hint else
                     replace(case, platform={**case.platform, "v_turn_max": float(faster[1])},
                             name=f"{case.name}_v_turn_max"))
            for x in run_cell(other, mode, scheme, h, out, fmu_dir):
                rows.append({**x, "mode": "seam_standoff (suggested)", "seam": case.name})
        elif mode == "singularity_avoidance" and confirm:
            demo_path = path.with_name(f"{path.stem}_demo.toml")       # refused as it is: a demonstration
            write_text(demo_path, path.read_text(encoding="utf-8") + '\n[quality]\nexpect = "fail"\n')
            demo = scenario.load(demo_path).with_overrides(settings(scheme, h))
            m = acceptance_table.measure_scenario(demo, case.name, fmu_dir, deviation=False)
            row["confirmed"] = judge(m, h, case.corners, expected_fail=True)
            row["confirm_run"] = m
            if not row["confirmed"]:
                row["failures"].append("refused, but the run passes")
        return rows
    m = acceptance_table.measure_scenario(s, case.name, fmu_dir, deviation=False)
    fit = s.seam_fit and {"corners": len(s.seam_fit.get("corners", ())),
                          "max_deviation_m": s.seam_fit["max_deviation_m"]}
    failures = judge(m, h, case.corners)
    if case.measured_corners is not None and fit and fit["corners"] != case.measured_corners:
        failures.append(f"measured corners: {fit['corners']} of {case.measured_corners} found")
    return [{**m, **base, "refused": False, "fit": fit, "failures": failures}]


def judge_refusal(mode: str, r: dict) -> list[str]:
    """A Case 2 refusal must say where and what works; seam_standoff is to run (a refusal is reported)."""
    out = [f"refusal lacks {', '.join(r['lacks'])}"] if r["lacks"] else []
    if mode == "seam_standoff":
        out.append("seam_standoff refused")
    return out


def judge(m: dict, h: float, corners: bool, expected_fail: bool = False) -> list[str]:
    """Which acceptance criteria the run fails: at H <= 20 ms the tolerances, beyond, only completing.

    ``expected_fail``: the run is a demonstration (``quality.expect = "fail"``): its failed verdict items count.
    """
    if not m["completed"]:
        st = m["stopped"] or {}
        return [f"stopped at {st.get('time_s', math.nan):.2f} s"]
    if h > TOLERANCE_STEP_MAX + 1e-12:
        return []
    out = []
    if m["verdict_failed"] and (m["verdict"] != "PASS" or expected_fail):
        out.append(f"verdict {m['verdict']} ({', '.join(m['verdict_failed'])})")
    elif m["verdict"] not in ("PASS", None) and not expected_fail:
        out.append(f"verdict {m['verdict']}")
    late = m["R_E_after_10s_max_m"]
    if late is not None and late > R_E_MAX:
        out.append(f"|R-E| {1e3 * late:.3f} mm")
    th2 = m["theta_2_deg"]
    if th2 is not None and not (THETA_2_BAND[0] <= th2[0] and th2[1] <= THETA_2_BAND[1]):
        out.append(f"theta_2 {th2[0]:.1f}..{th2[1]:.1f} deg")
    c = m["clearance"]
    if c is None or c["min_m"] < CLEARANCE_MIN:
        out.append("clearance " + ("?" if c is None else f"{1e3 * c['min_m']:.1f} mm ({c['wheel']})"))
    e3 = m["torch_angle_after_10s_max_deg"]
    if e3 is not None and e3 > E3_MAX_DEG:
        out.append(f"|e_3| {e3:.2f} deg")
    lat = m["lateral_after_start_max_m"]
    if corners and lat is not None and lat > LATERAL_MAX:
        out.append(f"|e_2| {1e3 * lat:.3f} mm")
    return out


# ---------------------------------------------------------------------------------------------- table
HEADER = ("| seam | mode | scheme | H [ms] | completed | verdict | max \\|R−E\\| after 10 s [mm] | θ2 [deg] | "
          "least wheel clearance [mm] | max \\|e_3\\| after 10 s [deg] | lateral error after the start [mm] | "
          "acceptance |\n" + "|---" * 12 + "|")


def format_row(m: dict) -> str:
    """One Markdown row of :func:`run_cell`'s result."""
    dash = "—"
    seam = f"{m['seam']} ({m['note']}; {m['side']})"
    head = (seam, m["mode"], m["scheme"], f"{1e3 * m['step_s']:g}")
    verdict = "OK" if not m["failures"] else "FAIL: " + "; ".join(m["failures"])
    if m["refused"]:
        r = m["refusal"]
        msg = r["message"].split("(docs/model.md §6.9) ")[-1].split(".toml: ")[-1]
        if "confirmed" in m:
            msg += (" — run anyway: " + "; ".join(m["confirmed"]) if m["confirmed"] else " — run anyway: passes")
        cells = head + (f"refused (validate exit {r['status']})", dash, dash, dash, dash, dash, msg, verdict)
    else:
        st = m["stopped"]
        run = "yes" if m["completed"] else f"no: {st['time_s']:.2f} s ({(st['reason'] or '')[:100]})"
        late = dash if m["R_E_after_10s_max_m"] is None else f"{1e3 * m['R_E_after_10s_max_m']:.4f}"
        th2 = dash if m["theta_2_deg"] is None else f"{m['theta_2_deg'][0]:.1f} … {m['theta_2_deg'][1]:.1f}"
        c = m["clearance"]
        clear = dash if c is None else f"{1e3 * c['min_m']:.1f} ({c['wheel']}, {c['time_s']:.1f} s)"
        e3 = dash if m["torch_angle_after_10s_max_deg"] is None else f"{m['torch_angle_after_10s_max_deg']:.3f}"
        lat = m["lateral_after_start_max_m"]
        lateral = dash if lat is None else f"{1e3 * lat:.4f}" + ("" if m["corners"] else " (no corner)")
        if m.get("torch_to_measured_max_m") is not None:
            lateral += f"; torch to points {1e3 * m['torch_to_measured_max_m']:.3f}"
        if m.get("fit"):
            lateral += f"; fit {1e3 * m['fit']['max_deviation_m']:.3f} from the points, {m['fit']['corners']} corner(s)"
        cells = head + (run, m["verdict"] or dash, late, th2, clear, e3, lateral, verdict)
    return "| " + " | ".join(acceptance_table._cell(x) for x in cells) + " |"


def _run_cell(args: tuple) -> list[dict]:
    return run_cell(*args)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--seed", type=int, default=1, help="the family's seed")
    ap.add_argument("--classes", default=",".join(CLASSES), help="seam classes, comma-separated")
    ap.add_argument("--modes", default=",".join(MODES), help="platform modes, comma-separated")
    ap.add_argument("--steps", default=",".join(f"{h:g}" for h in STEPS_MS), help="steps H [ms], comma-separated")
    ap.add_argument("--schemes", default=",".join(SCHEMES), help="coupling schemes, comma-separated")
    ap.add_argument("--quick", action="store_true", help="H = 20 ms only (the largest step the tolerances hold at)")
    ap.add_argument("--no-confirm", action="store_true",
                    help="do not run the Case 2 seams its check refuses (by default: once each, at the first H "
                         "and scheme, as a demonstration, to see that the run does fail)")
    ap.add_argument("--jobs", type=int, default=1, help="runs at once, each in its own process")
    ap.add_argument("--fmu-dir", help="where the FMUs are built and looked up")
    ap.add_argument("--out", help="where the scenario files are written (default: a temporary directory)")
    ap.add_argument("--json", metavar="FILE", help="also write every cell's figures as JSON")
    args = ap.parse_args(argv)
    classes = tuple(x.strip() for x in args.classes.split(",") if x.strip())
    if not set(classes) <= set(CLASSES):
        ap.error(f"--classes {args.classes}: expected some of {', '.join(CLASSES)}")
    modes = [x.strip() for x in args.modes.split(",") if x.strip()]
    if not set(modes) <= set(MODES):
        ap.error(f"--modes {args.modes}: expected some of {', '.join(MODES)}")
    schemes = [x.strip() for x in args.schemes.split(",") if x.strip()]
    if not set(schemes) <= set(SCHEMES):
        ap.error(f"--schemes {args.schemes}: expected some of {', '.join(SCHEMES)}")
    steps = [0.02] if args.quick else [float(x) * 1e-3 for x in args.steps.split(",") if x.strip()]
    cases = generate(args.seed, classes)
    build_shipped(args.fmu_dir)
    with contextlib.ExitStack() as stack:
        out = args.out or stack.enter_context(tempfile.TemporaryDirectory(prefix="unseen_seams_"))
        Path(out).mkdir(parents=True, exist_ok=True)
        cells = [(c, mode, sc, h, out, args.fmu_dir, not args.no_confirm and (h, sc) == (steps[0], schemes[0]))
                 for c in cases for mode in modes for h in steps for sc in schemes]
        print(f"{len(cases)} seams, {len(cells)} cells on {args.jobs} process(es); seed {args.seed}; Python "
              f"{platform.python_version()}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}",
              file=sys.stderr, flush=True)
        print(HEADER, flush=True)
        t0, c0 = time.perf_counter(), time.process_time()
        u0 = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
        rows = []
        from concurrent.futures import ProcessPoolExecutor
        with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            for i, ms in enumerate(pool.map(_run_cell, cells)):
                for m in ms:
                    rows.append(m)
                    print(format_row(m), flush=True)
                    print(f"[{i + 1}/{len(cells)}] {m['seam']} {m['mode']} {m['scheme']} H = {1e3 * m['step_s']:g} "
                          f"ms: {'refused' if m['refused'] else 'completed' if m['completed'] else 'stopped'}"
                          f"{'' if m['refused'] else ', %.1f s' % m['wall_s']} "
                          f"(elapsed {time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
    bad = [m for m in rows if m["failures"]]
    cpu = time.process_time() - c0 + resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime - u0
    print(f"\n{len(rows)} rows, {len(bad)} failing, CPU {cpu:.0f} s (user, with the worker processes); "
          f"{time.perf_counter() - t0:.0f} s wall, "
          f"load {os.getloadavg()[0]:.2f}", flush=True)
    if args.json:
        from weldcosim.safeio import write_json
        write_json(Path(args.json), {"seed": args.seed, "rows": rows}, default=str)
    return 0


if __name__ == "__main__":
    sys.exit(main())
