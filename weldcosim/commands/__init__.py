"""The subcommands of ``weldcosim``: one module each (or one per group), registered in :data:`COMMANDS`.

To add a command: a line in :data:`COMMANDS` (name, help, module, description) and, in its
module, ``add_<name>_arguments(parser)`` and ``cmd_<name>(args) -> int``
(:class:`~weldcosim.commands.registry.Command`).  :func:`weldcosim.cli.parser` adds them all.

Start-up cost: a command's module is imported only when that command is parsed or its help is
shown.  Building the main parser then costs argparse alone, so ``weldcosim --version`` and
``--help`` take about 0.1 s of CPU in all (0.8-0.9 s when every module was imported up front).
A command's module imports what its arguments need at its top (paths, contract, limits);
what the command runs with (the runner, the scenario package, the master: pandas, fmpy,
numpy, about 0.6 s of CPU, ``python -X importtime``) is imported inside ``cmd_<name>``, so
``weldcosim CMD --help`` stays light too.  tests/test_cli.py checks that none of them loads
pandas, fmpy or matplotlib.
"""
from __future__ import annotations

from .registry import Command, CommandParser, Parser, add_command

__all__ = ["COMMANDS", "EPILOG", "Command", "CommandParser", "Parser", "add_command"]

EPILOG = ("Exit status: 0 done and within the scenario's [quality] tolerances (verdict PASS), or stopped on "
          "purpose before the seam end (--stop, run.stop: verdict NOT JUDGED, no pass); 1 the run stopped early "
          "(a failure, a NaN output, Ctrl-C, SIGTERM; results until then are written, marked completed: false) "
          "or a file could not be written; 2 a wrong scenario file, option or FMU; 3 done but out of tolerance "
          "(the weld verdict failed).")
"""The exit statuses, as ``--help`` prints them."""

COMMANDS = (
    Command("run", "run a scenario (default: the paper's Case 1)", "run",
            "Co-simulate a scenario and write results.csv, summary.json and the figures. FMUs that are missing "
            "or older than their sources are built first.", epilog=EPILOG),
    Command("resume", "continue a run from a checkpoint (weldcosim run --checkpoint-every T)", "resume",
            "Continue a checkpointed run to its stop time; the results equal an uninterrupted run's."),
    Command("validate", "check a scenario and its FMUs without running", "validate",
            "Check the scenario file and validate every FMU with fmpy; print the step order, the connections "
            "and the start pose."),
    Command("build", "build the component FMUs", "build",
            "Build the four component FMUs from components/ with pythonfmu (those up to date are skipped)."),
    Command("export", "export a scenario for another FMI tool (SSP, OSP, one FMU)", "export",
            "Write a scenario as an SSP 1.0 archive (any SSP host; weldcosim run system.ssp runs it back), as "
            "libcosim's OspSystemStructure.xml beside the FMUs, as one FMI 2.0 (or 3.0) co-simulation FMU of the "
            "whole closed loop (any FMU importer), or as the FMI Cross-Check folders of every FMU, with every "
            "parameter and every input's consistent initial value. See docs/hosts.md."),
    Command("doctor", "check that the FMUs run here; print what a non-Python host needs", "doctor",
            "Load and step the FMUs in this interpreter and in a fresh subprocess, print the versions they run "
            "on and the environment lines (libpython preload, PYTHONPATH) a host that is not a Python process "
            "needs."),
    Command("sweep", "run many variations of a scenario, each in its own process", "sweep",
            "Run a sweep file's runs (docs/scenarios.md, Sweeps); an interrupted sweep resumes where it stopped."),
    Command("check-fmu", "check that an FMU can play a role (statically and live)", "checkfmu",
            "Contract, declared and measured dependencies, module collisions, initialization mode, FMU-state "
            "replay and a short closed-loop run against the built-in component (docs/replacing.md). Exit "
            "status 1 on an error."),
    Command("new-component", "write a template for a replacement FMU", "kit",
            "Write a replacement component (a copy of the role's built-in one), a test and a README with the "
            "build, check and run lines (docs/replacing.md)."),
    Command("build-component", "build a component module of your own into an FMU", "kit",
            "Build a weldcosim.fmu.Component subclass into an FMU whose Python module is named after its "
            "content (two versions never collide in one process)."),
    Command("compare", "the summaries and figures of several runs side by side", "compare",
            "Print the runs' summaries as one table and write compare.png (|R-E|, e_2, theta_2, wheel speeds "
            "overlaid)."),
    Command("scenarios", "list the shipped scenarios (any command takes their names)", "catalog",
            "The shipped scenarios: name, seam, platform mode and what each shows. run, validate, export and a "
            "sweep's base take these names."),
    Command("docs", "list the documentation, or print one document (a docs/*.md file by name)", "catalog",
            "The documents the messages cite, shipped with the package: weldcosim docs errors prints "
            "docs/errors.md."),
)
"""Every subcommand, in the order of ``weldcosim --help``."""
