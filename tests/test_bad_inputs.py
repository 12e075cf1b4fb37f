"""A table of bad inputs and faults: each gives its exit status, one message naming the file,
key or variable, no traceback, and keeps what it should (docs/errors.md lists the messages)."""
import json
import math
from pathlib import Path

import pandas as pd
import pytest

from weldcosim.cli import main
from weldcosim.laws.seam import Seam

BASE = '''name = "t"
[seam]
x0 = 0.0
y0 = 0.0
phi0_deg = 0.0
segments = [{ type = "line", length = 0.2 }]
[start.on_seam]
[components.platform_controller.parameters]
mode = "singularity_avoidance"
'''
LINE = [(0.005 * i, 0.0) for i in range(41)]


def _csv(pts):
    return "x,y\n" + "".join(f"{x:.6f},{y:.6f}\n" for x, y in pts)


SEAM = '[seam]\nx0 = 0.0\ny0 = 0.0\nphi0_deg = 0.0\nsegments = [{ type = "line", length = 0.2 }]'


def measured(points_text, extra=""):
    return {"s.toml": BASE.replace(SEAM, f'[seam]\ncsv = "p.csv"{extra}'), "p.csv": points_text}


def edit(old, new):
    assert old in BASE
    return {"s.toml": BASE.replace(old, new)}


def plus(text):
    return {"s.toml": BASE + text}


CASE2 = (Path(__file__).resolve().parent.parent / "scenarios" / "paper_case2.toml").read_text()

HAIRPIN = LINE + [(0.2 + 0.01 * math.sin(a), 0.01 - 0.01 * math.cos(a)) for a in [k * math.pi / 11 for k in range(1, 12)]] \
    + [(0.2 - 0.005 * i, 0.02) for i in range(1, 30)]

# out along a line, round a loop, and back along the same line: points that revisit
_LOOP_SEAM = Seam({"x0": 0.0, "y0": 0.0, "phi0": 0.0, "segments": [
    {"type": "line", "length": 0.2}, {"type": "arc", "radius": 0.01, "angle_deg": 180},
    {"type": "arc", "radius": 0.01, "angle_deg": 90}, {"type": "arc", "radius": 0.01, "angle_deg": -90},
    {"type": "line", "length": 0.15}]})
LOOP = [_LOOP_SEAM.at(0.002 * i)[:2] for i in range(int(_LOOP_SEAM.length / 0.002) + 1)]

# id, files (name -> text or bytes), extra arguments, exit status, message (regex), what is kept
CASES = [
    # --- the scenario file itself
    ("binary file", {"s.toml": b"\x00\xff\xfe\x00garbage\x89PNG"}, [], 2, r"s\.toml: not a UTF-8 text file", None),
    ("utf-16 file", {"s.toml": BASE.encode("utf-16")}, [], 2, r"s\.toml: not a UTF-8 text file", None),
    ("not toml", {"s.toml": "name = \n[seam"}, [], 2, r"s\.toml: not valid TOML", None),
    ("missing file", {}, [], 2, r"s\.toml: scenario file not found", None),
    ("unknown top key", plus("[robott]\nb = 0.1\n"), [], 2, r"robott", None),
    ("bad name", edit('name = "t"', 'name = "a/b"'), [], 2, r"name.*it names the output", None),
    # --- seam
    ("no seam", {"s.toml": BASE.split("[seam]")[0] + "[start.on_seam]\n"}, [], 2, r"seam", None),
    ("empty segments", edit('segments = [{ type = "line", length = 0.2 }]', "segments = []"), [], 2,
     r"seam\.segments", None),
    ("negative length", edit("length = 0.2", "length = -0.2"), [], 2, r"segments\[0\]\.length.*positive", None),
    ("unknown segment type", edit('type = "line"', 'type = "spline"'), [], 2, r"segments\[0\]\.type", None),
    ("radius below 1 mm", edit('{ type = "line", length = 0.2 }', '{ type = "line", length = 0.2 }, '
                               '{ type = "arc", radius = 0.0002, angle_deg = 90 }'), [], 2, r"segments\[1\].*curvature", None),
    ("arc with angle and length", edit('{ type = "line", length = 0.2 }', '{ type = "line", length = 0.2 }, '
                                       '{ type = "arc", radius = 0.1, angle_deg = 9, length = 0.1 }'), [], 2,
     r"segments\[1\]: an arc takes two of", None),
    ("seam file in UTF-16", {"s.toml": BASE.replace(SEAM, '[seam]\nfile = "q.toml"'),
                             "q.toml": "x0 = 0\n".encode("utf-16")}, [], 2, r"q\.toml: not a UTF-8", None),
    # --- measured points
    ("points that double back", measured(_csv(LINE + [(0.2 - 0.005 * i, 0.0005) for i in range(1, 21)])), [], 2,
     r"p\.csv: line 42: the points turn by 17\d deg.*double back", None),
    ("a 90 degree kink without corners", measured(_csv(LINE + [(0.2, 0.005 * i) for i in range(1, 21)]),
                                                  "\ncorners = false"), [], 2,
     r"p\.csv: line 42: the points turn by 90 deg", None),
    ("points that revisit", measured(_csv(LOOP)), [], 2, r"seam\.csv.*revisit or reverse", None),
    ("a fit tolerance above 2 mm", measured(_csv(HAIRPIN), "\ntolerance = 0.005"), [], 2,
     r"seam\.tolerance: expected a distance in \(0, 0\.002\] m", None),
    ("points in mm", measured(_csv([(1000 * x, y) for x, y in LINE])), [], 2, r"p\.csv.*expected metres", None),
    ("a gap", measured(_csv(LINE[:20] + [(x + 0.3, y) for x, y in LINE[20:]])), [], 2, r"p\.csv.*not continuous", None),
    ("no header", measured(_csv(LINE)[4:]), [], 2, r"p\.csv: expected a header line", None),
    ("a word for a number", measured("x,y\n0,0\n0.1,zero\n"), [], 2, r"p\.csv: line 3: expected numbers in columns x, y", None),
    ("binary points", measured(b"\xff\xfe\x00\x01"), [], 2, r"p\.csv: cannot read", None),
    ("too few points", measured(_csv(LINE[:4])), [], 2, r"p\.csv: expected at least 6 points", None),
    # --- weld, start
    ("negative speed", plus("[weld]\nspeed = -0.0075\n"), [], 2, r"weld\.speed: expected a number > 0", None),
    ("s0 beyond the seam", plus("[weld]\ns0 = 5.0\n"), [], 2, r"weld\.s0", None),
    ("start at the singularity", edit("[start.on_seam]", '[start]\nx_P = 0.0\ny_P = -0.3\nphi_P_deg = 0\n'
                                      'theta_deg = [90, 2, -2]'), [], 2, r"theta_2 = 2\.00 deg.*elbow branch", None),
    ("start beyond the singularity", edit("[start.on_seam]", '[start]\nx_P = 0.0\ny_P = -0.3\nphi_P_deg = 0\n'
                                          'theta_deg = [90, -30, -2]'), [], 2, r"theta_2 = -30\.00 deg", None),
    ("two joint angles", edit("[start.on_seam]", '[start]\nx_P = 0.0\ny_P = -0.3\nphi_P_deg = 0\n'
                              'theta_deg = [90, 60]'), [], 2, r"start\.theta_deg.*three", None),
    ("torch out of reach", edit("[start.on_seam]", "[start.on_seam]\noffset = [0.0, 2.0]"), [], 2, r"start", None),
    # --- run
    ("step as a word", plus('[run]\nstep = "fast"\n'), [], 2, r"run\.step", None),
    ("negative step", plus("[run]\nstep = -0.01\n"), [], 2, r"run\.step: expected a number > 0", None),
    ("unknown scheme", plus('[run]\nscheme = "euler"\n'), [], 2, r"run\.scheme.*gauss-seidel", None),
    ("interval not a multiple", plus("[run]\nstep = 0.01\noutput_interval = 0.015\n"), [], 2,
     r"run\.output_interval.*multiple", None),
    ("outputs not a list", plus('[run]\noutputs = "plant.x_E"\n'), [], 2, r"run\.outputs", None),
    ("1 us step (a units typo)", BASE, ["--step", "1e-6"], 2, r"run\.step = 1e-06 s.*--force", None),
    # --- components, connections, quality, events
    ("unknown role", plus("[components.welder]\nfmu = 'x.fmu'\n"), [], 2, r"components.*welder", None),
    ("missing replacement FMU", plus("[components.sensor]\nfmu = 'nowhere.fmu'\n"), [], 2,
     r"components\.sensor\.fmu.*not found", None),
    ("unknown mode", edit('mode = "singularity_avoidance"', 'mode = "turbo"'), [], 2,
     r"components\.platform_controller\.parameters\.mode", None),
    ("connection to nowhere", plus("[[connections]]\nfrom = 'plant.x_E'\nto = 'sensor.nothing'\n"), [], 2,
     r"sensor\.nothing|nothing", None),
    ("quality unknown key", plus("[quality]\nlateral = 1\n"), [], 2, r"quality.*lateral", None),
    ("quality band reversed", plus("[quality]\ntheta_2_band_deg = [150, 30]\n"), [], 2, r"quality\.theta_2_band_deg", None),
    ("quality expect", plus('[quality]\nexpect = "maybe"\n'), [], 2, r"quality\.expect", None),
    ("event action", plus("[[events]]\nat = 1.0\ninput = 'sensor.y_E'\naction = 'shove'\nvalue = 1\n"), [], 2,
     r"events\[0\]\.action", None),
    ("event on an output", plus("[[events]]\nat = 1.0\ninput = 'sensor.e_2'\naction = 'set'\nvalue = 0\n"),
     ["--stop", "2"], 2, r"events\[0\]\.input: expected a Real input of sensor .*found a Real output", None),
    ("event on a parameter", plus("[[events]]\nat = 1.0\ninput = 'plant.r'\naction = 'set'\nvalue = 0\n"),
     [], 2, r"events\[0\]\.input: .*parameter.*fixed during a run", None),
    # --- options
    ("--set without =", BASE, ["--set", "run.step"], 2, r"--set 'run\.step': expected KEY=VALUE", None),
    ("--set unknown key", BASE, ["--set", "run.steps=0.1"], 2, r"steps", None),
    ("--stop nan", BASE, ["--stop", "nan"], 2, r"stop", None),
    ("--out is a file", {"s.toml": BASE, "out": "x"}, ["--out", "{tmp}/out"], 2, r"out: exists and is not a directory",
     None),
    # --- faults during and after the run
    ("results.csv in the way", {"s.toml": BASE, "o/results.csv/x": "x"}, ["--stop", "1"], 1,
     r"results\.csv: cannot write", "summary"),
    ("summary.json in the way", {"s.toml": BASE, "o/summary.json/x": "x"}, ["--stop", "1"], 1,
     r"summary\.json: cannot write", "csv"),
    ("the seam lost", edit("[start.on_seam]", "[start.on_seam]\ntorch_angle_deg = 90\noffset = [0.0, 0.049]"),
     ["--stop", "3", "--set", "components.sensor.parameters.range_max=0.04"], 2, r"start", None),
    # Case 2 under Jacobi at 50 ms holds (docs/model.md §8.9): a watchdog far tighter than its wheel steps trips
    ("a coupling that oscillates", CASE2, ["--scheme", "jacobi", "--step", "0.05", "--stop", "10", "--set",
                                           "components.platform_controller.parameters.jump_max=0.05"], 1,
     r"stopped early: .*oscillat", "both"),
    # a 2 mm fillet failed the verdict (1.4 mm lateral error) before step-exact tracking (docs/model.md §8.8)
    ("a 2 mm corner welds", edit('segments = [{ type = "line", length = 0.2 }]',
                                 'segments = [{ type = "line", length = 0.12 }, { type = "arc", radius = '
                                 '0.002, angle_deg = 90 }, { type = "line", length = 0.12 }]'),
     [], 0, r"verdict +PASS", "both"),
    pytest.param("a torch-angle typo fails the verdict", edit("[start.on_seam]", "[start.on_seam]\ntorch_angle_deg = 9"),
                 [], 3, r"tracking_error_m +worst 1\d\.\d+ mm", "both", marks=pytest.mark.slow,
                 id="a torch-angle typo fails the verdict"),
]


SLOW = {"results.csv in the way", "summary.json in the way", "a coupling that oscillates",
        "a 2 mm corner welds"}           # whole runs with figures: in CI, not in the fast subset
PARAMS = [c if type(c) is not tuple else
          pytest.param(*c, id=c[0], marks=[pytest.mark.slow] if c[0] in SLOW else []) for c in CASES]


@pytest.mark.parametrize("name, files, args, code, message, kept", PARAMS)
def test_bad_input_or_fault(tmp_path, capsys, fmu_dir, name, files, args, code, message, kept):
    if isinstance(files, str):
        files = {"s.toml": files}
    for rel, text in files.items():
        p = tmp_path / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(text if isinstance(text, bytes) else text.encode())
    out = tmp_path / "o"
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    argv = ["run", str(tmp_path / "s.toml"), *(["--out", str(out)] if "--out" not in args else []), *args,
            "--fmu-dir", str(fmu_dir)]
    rc = main(argv)
    cap = capsys.readouterr()
    assert rc == code, cap.err
    assert "Traceback" not in cap.err + cap.out
    import re
    text = cap.err if code in (1, 2) else cap.out
    assert re.search(message, text, re.S), text
    if code == 2:
        errors = [ln for ln in cap.err.splitlines() if ln.startswith("error:")]
        assert len(errors) == 1, cap.err                         # one message
        assert str(tmp_path) in errors[0] or "--" in errors[0]   # naming the file (or the option)
        assert not (out / "results.csv").is_file()               # nothing half-written
    if kept in ("summary", "both"):
        summary = json.loads((out / "summary.json").read_text())
        assert "completed" in summary and ("verdict" in summary or not summary["completed"])
    if kept in ("csv", "both"):
        assert len(pd.read_csv(out / "results.csv")) > 2
    if code == 1:
        assert len([ln for ln in cap.err.splitlines() if ln.startswith("error:")]) == 1, cap.err


def test_a_bom_is_accepted(tmp_path):
    from weldcosim import scenario as sc
    p = tmp_path / "bom.toml"
    p.write_bytes(b"\xef\xbb\xbf" + BASE.encode())
    assert sc.load(p).seam.length == pytest.approx(0.2)


def test_the_table_has_forty_cases_and_every_message_class_is_documented():
    assert len(CASES) >= 40
    doc = (Path(__file__).resolve().parents[1] / "docs" / "errors.md").read_text()
    for phrase in ("not a UTF-8 text file", "not valid TOML", "double back", "revisit or reverse",
                   "at its own arc length", "elbow branch", "--force", "another run", "cannot write",
                   "interrupted", "verdict", "events[", "exit status"):
        assert phrase in doc, phrase
