"""Scenario files: loading, validation messages, start on the seam, replacement FMUs."""
import math
import shutil
from pathlib import Path

import pytest

from weldcosim import scenario as sc
from weldcosim.master import Master

SHIPPED = sorted(sc.SCENARIO_DIR.glob("*.toml"))

BASE = """
[seam]
x0 = 0.0
y0 = 0.0
phi0_deg = 0.0
segments = [{ type = "line", length = 0.3 }]

[start.on_seam]
"""


def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_shipped_scenarios_load_and_say_what_they_show():
    assert {p.stem for p in SHIPPED} >= {"paper_case1", "paper_case2", "straight", "corner", "s_curve",
                                         "circle", "measured"}
    for p in SHIPPED:
        s = sc.load(p)
        assert len(s.description) > 80, p
        assert 0 < s.start["theta"][1] < math.pi


def test_stop_defaults_to_seam_length_over_speed(tmp_path):
    s = sc.load(write(tmp_path, BASE + "[weld]\nspeed = 0.01\n"))
    assert s.stop == pytest.approx(30.0)
    assert s.step == 0.01 and s.scheme == "gauss-seidel"


def test_start_on_seam_reproduces_the_paper_start():
    explicit = sc.load(sc.SCENARIO_DIR / "paper_case1.toml")
    text = (sc.SCENARIO_DIR / "paper_case1.toml").read_text()
    head, _, tail = text.partition("[start]")
    tail = tail[tail.index("[components"):]
    on_seam = head + """[start.on_seam]
offset = [-0.005, -0.005]
torch_angle_deg = 105
platform_heading_deg = 0.30
""" + tail
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        derived = sc.load(write(Path(d), on_seam))
    for k in ("x_P", "y_P", "phi_P"):
        assert derived.start[k] == pytest.approx(explicit.start[k], abs=1e-9)
    assert derived.start["theta"] == pytest.approx(explicit.start["theta"], abs=1e-9)


@pytest.mark.parametrize("extra,match", [
    ("[run]\nsteps = 0.01\n", r"run.steps: unknown key \(did you mean 'step'\?\)"),
    ("[run]\nstep = 'fast'\n", r"run.step: expected a finite number, found 'fast'"),
    ("[run]\nstep = -0.01\n", r"run.step: expected a number > 0"),
    ("[run]\nscheme = 'jacoby'\n", r"run.scheme: expected one of .* \(did you mean 'jacobi'\?\)"),
    ("[weld]\nspeed = 0\n", r"weld.speed: expected a number > 0"),
    ("[weld]\ns0 = 0.5\n", r"weld.s0: expected an arc length before the seam end"),
    ("[robot]\nl_2 = -0.15\n", r"robot.l_2: expected a number > 0"),
    ("[components.sensor]\nfmu = 'missing.fmu'\n", r"components.sensor.fmu: file .*missing.fmu not found"),
    ("[components.platform_controller.parameters]\nmod = 'schedule'\n", r"did you mean 'mode'"),
    ("[components.platform_controller.parameters]\nk_phi = 'high'\n", r"k_phi: expected a number \[1/s\], found 'high'"),
    ("[components.welder]\n", r"components.welder: unknown key"),
    ("[[connections]]\nfrom = 'plant.x_E'\n", r"connections\[0\].to: missing"),
    # the checks the FMUs apply, before any FMU runs
    ("[components.platform_controller.parameters]\nmode = 'foo'\n",
     r"components.platform_controller.parameters.mode: parameter mode = 'foo': expected one of schedule"),
    ("[components.manipulator_controller.parameters]\nk_1 = -1\n",
     r"components.manipulator_controller.parameters.k_1: .*expected a finite value > 0"),
    ("[components.platform_controller.parameters]\nschedule = 'garbage'\n", r"schedule.*not valid JSON"),
    ("[components.platform_controller.parameters]\njump_count = 2.5\n", r"jump_count: expected an integer"),
    ("[run]\noutput_interval = 0.015\n", r"run.output_interval: expected a multiple of the step 0.01 s"),
])
def test_errors_name_the_file_key_and_expectation(tmp_path, extra, match):
    p = write(tmp_path, BASE + extra)
    with pytest.raises(sc.ScenarioError, match=match) as exc:
        sc.load(p)
    assert str(p) in str(exc.value)


def test_name_must_be_a_plain_directory_name(tmp_path):
    with pytest.raises(sc.ScenarioError, match="name: expected letters"):
        sc.load(write(tmp_path, "name = '../up'\n" + BASE))


def test_top_level_typo_and_bad_toml(tmp_path):
    with pytest.raises(sc.ScenarioError, match=r"sean: unknown key \(did you mean 'seam'\?\)"):
        sc.load(write(tmp_path, BASE + "[sean]\n"))
    with pytest.raises(sc.ScenarioError, match="not valid TOML"):
        sc.load(write(tmp_path, "[seam\n"))
    with pytest.raises(sc.ScenarioError, match="segments\\[0\\].length: expected a positive number"):
        sc.load(write(tmp_path, BASE.replace("length = 0.3", "length = -0.3")))


def test_start_beyond_the_measuring_range_is_rejected(tmp_path):
    far = BASE.replace("[start.on_seam]\n", "[start.on_seam]\noffset = [0.0, 0.06]\n")
    with pytest.raises(sc.ScenarioError, match=r"start: the torch starts 60.0 mm from .*range_max = 50 mm"):
        sc.load(write(tmp_path, far))
    ok = far + "[components.sensor.parameters]\nrange_max = 0.1\n"
    assert sc.load(write(tmp_path, ok)).start["theta"][1] > 0


def test_explicit_start_lists_are_checked(tmp_path):
    both = BASE.replace("[start.on_seam]\n", "[start]\nx_P = 0\ny_P = -0.3\nphi_P = 0\n"
                                              "theta = [1, 2, -1]\ntheta_deg = [55, 110, -60]\n")
    with pytest.raises(sc.ScenarioError, match="start.theta: give either theta"):
        sc.load(write(tmp_path, both))
    nan = BASE.replace("[start.on_seam]\n", "[start]\nx_P = 0\ny_P = -0.3\nphi_P = 0\ntheta = [1, nan, -1]\n")
    with pytest.raises(sc.ScenarioError, match="start.theta: expected three finite joint angles"):
        sc.load(write(tmp_path, nan))


def test_unreachable_or_singular_start_is_rejected(tmp_path):
    with pytest.raises(sc.ScenarioError, match="start.on_seam.torch_in_platform: the arm cannot put the torch"):
        sc.load(write(tmp_path, BASE + "torch_in_platform = [0.6, 0.0]\n"))
    explicit = BASE.replace("[start.on_seam]\n", "[start]\nx_P = 0\ny_P = -0.3\nphi_P = 0\ntheta_deg = [90, 0, 0]\n")
    with pytest.raises(sc.ScenarioError, match="singularity"):
        sc.load(write(tmp_path, explicit))


def test_measured_seam_is_smoothed_and_checked(tmp_path):
    s = sc.load(sc.SCENARIO_DIR / "measured.toml")
    assert s.seam_fit["max_deviation_m"] < 0.5e-3
    # continuous heading and curvature along the whole clothoid chain
    kappas = [s.seam.at(x)[3] for x in (i * s.seam.length / 400 for i in range(401))]
    assert max(abs(a - b) for a, b in zip(kappas, kappas[1:])) < 0.5
    gap = tmp_path / "gap.csv"
    gap.write_text("x,y\n" + "".join(f"{0.01 * i},0\n" for i in range(10)) + "".join(
        f"{0.5 + 0.01 * i},0\n" for i in range(10)))
    with pytest.raises(sc.ScenarioError, match="not continuous: a gap of"):
        sc.measured_seam(gap)
    friendly = tmp_path / "friendly.csv"
    pts = "".join(f"{0.01 * i:.3f},{0.01 * math.sin(10 * 0.01 * i):.6f}\n" for i in range(30))
    friendly.write_bytes(("\ufeffX,Y\n" + pts + "\n\n").encode("utf-8"))     # BOM, capitals, blank lines
    seam, fit = sc.measured_seam(friendly, smoothing=1e-6)
    assert seam.length == pytest.approx(0.29, rel=0.05)
    mm = tmp_path / "mm.csv"
    mm.write_text("x,y\n" + "".join(f"{10.0 * i},0\n" for i in range(30)))
    with pytest.raises(sc.ScenarioError, match="expected metres"):
        sc.measured_seam(mm)
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n0,0\n0.1,zero\n")
    with pytest.raises(sc.ScenarioError, match="line 3: expected numbers in columns x, y"):
        sc.measured_seam(bad)


def test_a_replacement_fmu_is_one_line_and_is_checked_against_the_contract(tmp_path, fmus):
    mine = tmp_path / "MySensor.fmu"
    shutil.copy(fmus["sensor"], mine)
    s = sc.load(write(tmp_path, BASE + f"[components.sensor]\nfmu = '{mine}'\n[run]\nstop = 1.0\n"))
    system = s.system(fmus["plant"].parent)
    assert system.instances["sensor"].path == mine
    df = Master(system, 0.01).run(s.stop).raise_for_status().data
    assert df["sensor.s_R"].iloc[-1] == pytest.approx(0.0075)
    wrong = sc.load(write(tmp_path, BASE + f"[components.sensor]\nfmu = '{fmus['plant']}'\n"))
    with pytest.raises(sc.ScenarioError, match="cannot play the role 'sensor'.*missing output e_1 \\[m\\]"):
        wrong.system(fmus["plant"].parent)


def test_a_replacement_with_fewer_parameters_gets_only_those(tmp_path, fmus):
    """A sensor FMU without s_0 and range_max: the derived s_0 is left out, not an error."""
    import zipfile
    mine = tmp_path / "LeanSensor.fmu"
    with zipfile.ZipFile(fmus["sensor"]) as src, zipfile.ZipFile(mine, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'name="s_0"', b'name="s_start"').replace(b'name="range_max"', b'name="reach"')
            dst.writestr(item, data)
    s = sc.load(write(tmp_path, BASE + f"[components.sensor]\nfmu = '{mine}'\n"))
    system = s.system(fmus["plant"].parent)
    assert "s_0" not in system.instances["sensor"].parameters
    assert system.instances["sensor"].parameters["v_weld"] == 0.0075
    wrong = sc.load(write(tmp_path, BASE + f"[components.sensor]\nfmu = '{mine}'\nparameters = {{ range_max = 0.1 }}\n"))
    with pytest.raises(sc.ScenarioError, match="components.sensor.parameters.range_max: LeanSensor.fmu has no parameter 'range_max'.*--set components.sensor.parameters.range_max="):
        wrong.system(fmus["plant"].parent)
    derived = write(tmp_path, BASE + "[components.sensor.parameters]\ns_0 = 0.1\n")
    with pytest.raises(sc.ScenarioError, match=r"components.sensor.parameters.s_0: set by the scenario's \[weld\]"):
        sc.load(derived)


def test_unknown_recorded_output_names_run_outputs(tmp_path, fmus):
    s = sc.load(write(tmp_path, BASE + "[run]\noutputs = ['plant.x_Q']\n"))
    with pytest.raises(sc.ScenarioError, match=r"run.outputs: 'plant.x_Q': .*no variable 'x_Q'"):
        s.system(fmus["plant"].parent)


def test_extra_connection_replaces_the_default_one(tmp_path, fmus):
    text = BASE + """
[[connections]]
from = "plant.v_P"
to = "manipulator_controller.v_P"
"""
    s = sc.load(write(tmp_path, text))
    system = s.system(fmus["plant"].parent)
    into = [c for c in system.connections if (c.dst, c.dst_var) == ("manipulator_controller", "v_P")]
    assert len(into) == 1 and into[0].src == "plant"


def test_overrides_use_dotted_keys_and_the_checks_of_the_file():
    s = sc.load(sc.SCENARIO_DIR / "paper_case1.toml")
    o = s.with_overrides({"run.step": 0.002, "components.platform_controller.parameters.k_phi": 0.4,
                          "seam.segments[1].radius": 0.25, "run.output_interval": None})
    assert o.step == 0.002 and o.output_interval is None
    assert o.components["platform_controller"].parameters["k_phi"] == 0.4
    assert o.seam.length != s.seam.length and o.seam.segments[1] != s.seam.segments[1]
    assert s.step == 0.001 and s.output_interval == 0.01          # the original is unchanged
    assert list(o.overrides) == ["run.step", "components.platform_controller.parameters.k_phi",
                                 "seam.segments[1].radius", "run.output_interval"]
    # the same messages as a file, naming the overridden keys
    with pytest.raises(sc.ScenarioError, match=r"paper_case1.toml \(overridden: run.step\): run.output_interval: "
                                               r"expected a multiple of the step 0.003 s"):
        s.with_overrides({"run.step": 0.003})
    with pytest.raises(sc.ScenarioError, match=r"run.step: expected a number > 0, found -1"):
        s.with_overrides({"run.step": -1})
    with pytest.raises(sc.ScenarioError, match=r"components.platform_controller.parameters.jump_count: "
                                               r"expected an integer"):
        s.with_overrides({"components.platform_controller.parameters.jump_count": 2.5})
    with pytest.raises(sc.ScenarioError, match=r"set by the scenario's \[robot\] table"):
        s.with_overrides({"components.plant.parameters.l_1": 0.3})
    with pytest.raises(sc.ScenarioError, match=r"no element \[9\]"):
        s.with_overrides({"seam.segments[9].radius": 0.3})
    with pytest.raises(sc.ScenarioError, match=r"unknown key \(did you mean 'weld'\?\)"):
        s.with_overrides({"wled.speed": 0.01})
    # robot keys reach every FMU that has the parameter
    r = s.with_overrides({"robot.l_1": 0.26, "start": {"on_seam": {}}})
    assert r.parameters("plant")["l_1"] == r.parameters("platform_controller")["l_1"] == 0.26
    assert r.parameters("sensor").keys() >= {"seam", "v_weld", "s_0"} and "l_1" not in r.parameters("sensor")


# ---------------------------------------------------------------- measured CSVs and seams of pieces

START = "\n[start.on_seam]\n"


def _wave(path, scale=1.0, header="x,y", time_column=False):
    rows = [(f"{i}," if time_column else "") + f"{scale * 0.01 * i:.6f},{scale * 0.01 * math.sin(5 * 0.01 * i):.8f}"
            for i in range(40)]
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    return path


def test_a_csv_declares_its_columns_unit_and_start_heading(tmp_path):
    ref, _ = sc.measured_seam(_wave(tmp_path / "m.csv"), smoothing=1e-8)
    _wave(tmp_path / "mm.csv", 1000.0, "t_s,X_mm,Y_mm", time_column=True)

    def text(extra="", unit="mm", columns='["X_mm", "Y_mm"]'):
        return (f'[seam]\ncsv = "mm.csv"\ncolumns = {columns}\nunit = "{unit}"\nsmoothing = 1e-8\n{extra}' + START)
    s = sc.load(write(tmp_path, text("phi0_deg = 3.0\n")))
    assert s.seam.length == pytest.approx(ref.length, rel=1e-6)
    assert abs(s.seam_fit["start_heading_deviation_deg"]) < 2.0
    with pytest.raises(sc.ScenarioError, match=r"seam.phi0_deg: declared start heading 90.00 deg, but the points"):
        sc.load(write(tmp_path, text("phi0_deg = 90\n")))
    with pytest.raises(sc.ScenarioError, match=r"seam.unit: expected one of m, mm, found 'inch'"):
        sc.load(write(tmp_path, text(unit="inch")))
    with pytest.raises(sc.ScenarioError, match=r"naming the columns X, Y \(mm\)"):
        sc.load(write(tmp_path, text(columns='["X", "Y"]')))


def _pieces(third):
    return ('[seam]\npieces = [\n'
            '    { x0 = 0.0, y0 = 0.0, phi0_deg = 0.0, segments = [{ type = "line", length = 0.1 }] },\n'
            '    { file = "piece.toml" },\n'
            f'    {{ csv = "m.csv", smoothing = 1e-8, {third} }},\n]\n' + START)


def test_a_seam_of_pieces_joins_segments_files_and_csvs(tmp_path):
    (tmp_path / "piece.toml").write_text('x0 = 5\ny0 = 5\nphi0 = 1\nsegments = [{ type = "arc", radius = 0.1, angle_deg = 90 }]\n')
    ref, _ = sc.measured_seam(_wave(tmp_path / "m.csv"), smoothing=1e-8)
    # after the line and the quarter circle the seam is at (0.2, 0.1) heading 90 deg: place the CSV there
    x0, y0, phi0, _ = ref.at(0.0)
    rot = math.pi / 2 - phi0
    c, s_ = math.cos(rot), math.sin(rot)
    tx, ty = 0.2 - (c * x0 - s_ * y0), 0.1 - (s_ * x0 + c * y0)
    place = lambda dx: f'join = "check", translate = [{tx + dx!r}, {ty!r}], rotate_deg = {math.degrees(rot)!r}'
    s = sc.load(write(tmp_path, _pieces(place(0.0))))
    corner = 0.1 + 0.05 * math.pi
    assert s.seam.length == pytest.approx(corner + ref.length, rel=1e-9)
    assert s.seam.at(corner)[:3] == pytest.approx((0.2, 0.1, math.pi / 2), abs=1e-9)
    assert s.seam.at(s.seam.length)[:2] == pytest.approx(sc.placed(ref, (tx, ty), rot).end[:2], abs=1e-6)
    assert s.seam_fit["pieces"][0]["piece"] == 2
    # the same CSV joined tangentially: same length, its own start pose ignored
    assert sc.load(write(tmp_path, _pieces('join = "tangent"'))).seam.length == pytest.approx(s.seam.length)
    with pytest.raises(sc.ScenarioError, match=r"seam.pieces\[2\].join: the piece starts 5.00 mm"):
        sc.load(write(tmp_path, _pieces(place(0.005))))
    with pytest.raises(sc.ScenarioError, match=r"seam.pieces\[2\].rotate_deg: a piece joined tangentially"):
        sc.load(write(tmp_path, _pieces("rotate_deg = 3")))
    with pytest.raises(sc.ScenarioError, match=r"seam.pieces\[1\].join: expected one of tangent, check"):
        sc.load(write(tmp_path, _pieces('join = "tangent"').replace('{ file = "piece.toml" }', '{ file = "piece.toml", join = "glue" }')))


# ---------------------------------------------------------------- starts by e0, a world torch point, fixed joints

PAPER_SEAM_TOML = '''[seam]
x0 = 0.280
y0 = 0.400
phi0_deg = 0.0
segments = [{ type = "line", length = 0.150 }]
'''


def test_the_paper_start_by_e0_and_fixed_joints_reproduces_table_2(tmp_path):
    """Table 2: torch at (0.275, 0.395) m, phi_E = 15 deg, theta_0 = (55.58, 111.57, -62.45) deg."""
    from weldcosim import contract
    c, s = math.cos(math.radians(15)), math.sin(math.radians(15))
    e1, e2 = c * 0.005 + s * 0.005, -s * 0.005 + c * 0.005            # eq. (8) with R - E = (5, 5) mm
    text = PAPER_SEAM_TOML + f"[start.on_seam]\ne0 = [{e1!r}, {e2!r}]\ne3_0_deg = -15\ntheta_deg = [55.58, 111.57, -62.45]\n"
    st = sc.load(write(tmp_path, text)).start
    assert (st["x_P"], st["y_P"], st["phi_P"]) == pytest.approx((contract.X_P0, contract.Y_P0, contract.PHI_P0), abs=1e-12)
    assert st["theta"] == pytest.approx(contract.THETA_0, abs=1e-15)
    # the same start from the world torch point
    text = PAPER_SEAM_TOML + "[start.on_seam]\ntorch = [0.275, 0.395]\ne3_0_deg = -15\ntheta_deg = [55.58, 111.57, -62.45]\n"
    st2 = sc.load(write(tmp_path, text)).start
    assert (st2["x_P"], st2["y_P"], st2["phi_P"]) == pytest.approx((st["x_P"], st["y_P"], st["phi_P"]), abs=1e-12)


@pytest.mark.parametrize("keys,msg", [
    ("offset = [0, 0]\ne0 = [0, 0]\n", r"start.on_seam.e0: give one of offset, e0, torch for where the torch starts"),
    ("torch_angle_deg = 90\ne3_0 = 0.1\n", r"start.on_seam.e3_0: give one of"),
    ("theta_deg = [55.58, 111.57, -62.45]\nplatform_heading_deg = 3\n", r"platform_heading_deg: give one of theta"),
    ("theta_deg = [55.58, 111.57, -62.45]\ntorch_in_platform = [0, 0.3]\n", r"torch_in_platform: give one of theta"),
    ("e0 = [0, 'a']\n", r"start.on_seam.e0: expected two finite numbers in m"),
])
def test_start_keys_that_contradict_each_other_are_refused(tmp_path, keys, msg):
    with pytest.raises(sc.ScenarioError, match=msg):
        sc.load(write(tmp_path, PAPER_SEAM_TOML + "[start.on_seam]\n" + keys))


def test_a_start_outside_the_joint_limits_is_refused(tmp_path):
    text = PAPER_SEAM_TOML + ("[start.on_seam]\n[components.plant.parameters]\ntheta_3_min = -1.0\ntheta_3_max = 1.0\n")
    with pytest.raises(sc.ScenarioError, match=r"components.plant.parameters.theta_3_0|theta_3_0 = .*: expected a start "
                                               r"within the joint limits \[-1, 1\] rad"):
        sc.load(write(tmp_path, text))


# ---------------------------------------------------------------- parameters in degrees

def test_a_parameter_in_rad_may_be_given_in_degrees(tmp_path):
    text = PAPER_SEAM_TOML + ("[start.on_seam]\n[components.plant.parameters]\ntheta_1_max_deg = 170.0\n"
                              "theta_1_min = -1.0\n[components.platform_controller.parameters]\n"
                              "mode = \"seam_standoff\"\nheading_max_deg = 60\n")
    s = sc.load(write(tmp_path, text))
    assert s.parameters("plant")["theta_1_max"] == pytest.approx(math.radians(170.0), rel=1e-15)
    assert s.parameters("plant")["theta_1_min"] == -1.0
    assert s.parameters("platform_controller")["heading_max"] == pytest.approx(math.radians(60.0), rel=1e-15)
    assert "theta_1_max_deg" not in s.parameters("plant")


def test_a_parameter_given_in_rad_and_in_degrees_is_an_error(tmp_path):
    text = PAPER_SEAM_TOML + "[start.on_seam]\n[components.plant.parameters]\ntheta_1_max = 3.0\ntheta_1_max_deg = 170.0\n"
    with pytest.raises(sc.ScenarioError, match=r"components\.plant\.parameters\.theta_1_max: give either "
                                               r"theta_1_max \[rad\] or theta_1_max_deg \[deg\], not both"):
        sc.load(write(tmp_path, text))
