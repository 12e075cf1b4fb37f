"""The weldcosim command line."""
import json
import subprocess
import sys

from weldcosim import scenario
from weldcosim.cli import main


def test_help_lists_the_commands():
    out = subprocess.run([sys.executable, "-m", "weldcosim", "--help"], capture_output=True, text=True)
    assert out.returncode == 0
    assert "run" in out.stdout and "validate" in out.stdout


def test_run_writes_results_summary_and_figures(tmp_path, capsys):
    out = tmp_path / "case2"
    rc = main(["run", str(scenario.SCENARIO_DIR / "paper_case2.toml"), "--out", str(out), "--stop", "6",
               "--step", "0.02"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "|R-E|" in text and "theta_2" in text and "wheel clearance" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["step_s"] == 0.02 and summary["stop_s"] == 6 and summary["completed"]
    assert summary["distance_R_E_m"]["2s"] > 0
    head = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert head[0] == "time" and "plant.x_E" in head and "sensor.e_1" in head
    for name in ("path", "errors", "velocities", "platform_twist", "wheel_speeds", "joint_rates", "joint_angles"):
        assert (out / f"{name}.png").stat().st_size > 5000


def test_default_output_directory_is_runs_slash_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--stop", "0.5"]) == 0      # no scenario: the paper's Case 1
    assert (tmp_path / "runs" / "paper_case1" / "summary.json").is_file()


def test_validate_checks_without_running(capsys):
    assert main(["validate", str(scenario.SCENARIO_DIR / "corner.toml")]) == 0
    out = capsys.readouterr().out
    assert "plant -> sensor -> platform_controller -> manipulator_controller" in out and "valid" in out


def test_bad_scenario_gives_a_clear_error_and_exit_code_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[seam]\nx0 = 0\ny0 = 0\nphi0 = 0\nsegments = []\n[start.on_seam]\n")
    assert main(["run", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "bad.toml" in err and "segments" in err and "Traceback" not in err


def test_run_that_stops_early_says_why_and_keeps_results(tmp_path, capsys):
    out = tmp_path / "j"
    # a watchdog far tighter than the start's limited wheel steps of 0.2 rad/s (Case 2 under Jacobi no longer
    # oscillates by itself: docs/model.md §8.9)
    rc = main(["run", str(scenario.SCENARIO_DIR / "paper_case2.toml"), "--scheme", "jacobi", "--set",
               "components.platform_controller.parameters.jump_max=0.05", "--out", str(out)])
    assert rc == 1
    assert "oscillate" in capsys.readouterr().err
    assert json.loads((out / "summary.json").read_text())["completed"] is False


def test_bad_fmu_parameter_and_bad_options_are_scenario_errors(tmp_path, capsys):
    bad = tmp_path / "bad_mode.toml"
    bad.write_text((scenario.SCENARIO_DIR / "paper_case2.toml").read_text()
                   .replace('mode = "singularity_avoidance"', 'mode = "turbo"'))
    assert main(["validate", str(bad)]) == 2
    assert main(["run", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "components.platform_controller.parameters.mode" in err and "Traceback" not in err
    assert not (tmp_path / "o" / "results.csv").exists()
    for opts in (["--stop", "nan"], ["--step", "inf"], ["--stop", "0"]):
        assert main(["run", str(scenario.SCENARIO_DIR / "straight.toml"), *opts]) == 2
    afile = tmp_path / "afile"
    afile.write_text("")
    assert main(["run", str(scenario.SCENARIO_DIR / "straight.toml"), "--out", str(afile), "--stop", "1"]) == 2
    assert "not a directory" in capsys.readouterr().err


def test_version_and_every_option_is_described(capsys):
    import argparse

    import pytest

    from weldcosim import __version__
    from weldcosim.cli import parser
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"weldcosim {__version__}"
    ap = parser()
    subs = next(a for a in ap._actions if isinstance(a, argparse._SubParsersAction))
    assert {"run", "validate", "build", "export", "doctor", "sweep", "resume", "check-fmu", "new-component",
            "build-component", "compare"} <= set(subs.choices)
    for name, sub in subs.choices.items():
        assert sub.description, name
        for action in sub._actions:
            if not isinstance(action, argparse._HelpAction):
                assert action.help and len(action.help) > 10, (name, action.dest)
    assert "paper_case1.toml" in subs.choices["run"].format_help()


def test_set_overrides_any_key_and_is_checked_like_the_file(tmp_path, capsys):
    out = tmp_path / "o"
    rc = main(["run", str(scenario.SCENARIO_DIR / "paper_case2.toml"), "--out", str(out), "--stop", "0.5",
               "--set", "run.step=0.05", "--set", "components.platform_controller.parameters.k_phi=0.4"])
    assert rc == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["step_s"] == 0.05 and summary["stop_s"] == 0.5
    text = capsys.readouterr().out
    assert "wall time" in text and "in all" in text and "co-simulation loop" in text
    rc = main(["run", str(scenario.SCENARIO_DIR / "paper_case2.toml"), "--out", str(out),
               "--set", "components.platform_controller.parameters.k_phi=fast"])
    err = capsys.readouterr().err
    assert rc == 2 and "overridden: components.platform_controller.parameters.k_phi" in err
    assert "expected a number [1/s], found 'fast'" in err
    assert main(["run", str(scenario.SCENARIO_DIR / "paper_case2.toml"), "--set", "run.stpe=1"]) == 2
    assert "did you mean" in capsys.readouterr().err


# --- start-up, the command registry, logging, the progress bar -----------------------------------
_HEAVY = ("pandas", "fmpy", "matplotlib")
_PROBE = ("import sys\nfrom weldcosim.cli import main\ntry:\n    main(sys.argv[1:])\nexcept SystemExit:\n    pass\n"
          "print('loaded:', ' '.join(m for m in {heavy!r} if m in sys.modules), file=sys.stderr)\n")


def _loaded(*argv):
    """The heavy modules `weldcosim ARGV` imported, from a fresh interpreter."""
    r = subprocess.run([sys.executable, "-c", _PROBE.format(heavy=_HEAVY), *argv], capture_output=True, text=True,
                       timeout=120)
    line = next(ln for ln in r.stderr.splitlines() if ln.startswith("loaded:"))
    return r.stdout, line.removeprefix("loaded:").split()


def test_version_and_help_import_none_of_pandas_fmpy_matplotlib():
    from weldcosim import __version__
    from weldcosim.commands import COMMANDS
    out, heavy = _loaded("--version")
    assert out.strip() == f"weldcosim {__version__}" and heavy == []
    out, heavy = _loaded("--help")
    assert "check-fmu" in out and heavy == []
    for command in COMMANDS:
        out, heavy = _loaded(command.name, "--help")
        assert out.startswith(f"usage: weldcosim {command.name}") and heavy == [], (command.name, heavy)
    out, heavy = _loaded("scenarios")               # a command that runs does load what it needs
    assert "paper_case1" in out and "fmpy" in heavy


def test_a_command_loaded_when_needed_parses_and_helps_as_one_loaded_up_front():
    import argparse

    from weldcosim.cli import parser
    eager, lazy = parser(load=True), parser(load=False)
    subs = [next(a for a in ap._actions if isinstance(a, argparse._SubParsersAction)).choices for ap in (eager, lazy)]
    assert list(subs[0]) == list(subs[1])
    assert not any(p.loaded for p in subs[1].values())
    for name in subs[0]:
        assert subs[0][name].format_help() == subs[1][name].format_help(), name
    argv = ["run", "corner", "--step", "0.01", "--set", "run.stop=1", "--fmu-dir", "f"]
    a, b = eager.parse_args(argv), lazy.parse_args(argv)
    assert vars(a) == vars(b) and a.func is b.func and a.step == 0.01 and a.set == ["run.stop=1"]


def test_scheme_choices_of_the_command_line_are_the_schemes():
    from weldcosim.choices import SCHEME_NAMES
    from weldcosim.schemes import SCHEMES
    assert SCHEME_NAMES == tuple(SCHEMES)


def test_choices_of_the_command_line_are_the_names_the_engines_and_schemes_take():
    import argparse

    from weldcosim.choices import ENGINES, SCHEME_NAMES
    from weldcosim.cli import parser
    from weldcosim.sweep import engines
    assert engines.ENGINES is ENGINES
    subs = next(a for a in parser(load=True)._actions if isinstance(a, argparse._SubParsersAction)).choices
    (engine,) = [a for a in subs["sweep"]._actions if a.dest == "engine"]
    assert tuple(engine.choices) == ENGINES
    for command in ("run", "export"):
        (scheme,) = [a for a in subs[command]._actions if a.dest == "scheme"]
        assert tuple(scheme.choices) == SCHEME_NAMES, command


def test_quiet_hides_the_progress_and_errors_still_go_to_stderr(tmp_path, capsys):
    argv = ["run", str(scenario.SCENARIO_DIR / "paper_case2.toml"), "--stop", "2", "--step", "0.02"]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 0
    loud = capsys.readouterr()
    assert "paper_case2:  25%" in loud.err and "verdict" in loud.out        # not a terminal: log lines
    assert main(["-q", *argv, "--out", str(tmp_path / "b")]) == 0
    quiet = capsys.readouterr()
    assert "%" not in quiet.err and quiet.out.replace(str(tmp_path / "b"), "") .count("\n") == \
        loud.out.replace(str(tmp_path / "a"), "").count("\n")                  # the result text is the same
    assert main(["-q", "run", str(tmp_path / "missing.toml")]) == 2
    assert capsys.readouterr().err.startswith("error: ")


def test_progress_bar_on_a_terminal_is_tqdm_and_off_when_quiet():
    import io
    from types import SimpleNamespace

    from weldcosim.runner import ProgressBar

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    run = SimpleNamespace(n_steps=400, stop_time=4.0)
    for quiet in (False, True):
        tty = Terminal()
        bar = ProgressBar("case", stream=tty, quiet=quiet)
        bar.started(run)
        for step in range(1, 401):
            bar.stepped(run, step, step * 0.01)
        bar.finished(run, None)
        text = tty.getvalue()
        assert ("4.00/4.00 s" in text and text.startswith("\rcase [") and "elapsed" in text) != quiet, text
        assert quiet == (text == "")
