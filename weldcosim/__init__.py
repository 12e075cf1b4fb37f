"""weldcosim: decentralized motion control of a welding mobile manipulator as
four FMI 2.0 co-simulation FMUs (plant, sensor, manipulator controller,
platform controller) and a co-simulation master on fmpy.

Public API: :func:`weldcosim.scenario.load` and
:meth:`weldcosim.scenario.Scenario.with_overrides`,
:func:`weldcosim.runner.run_scenario`, :class:`weldcosim.system.System`,
:class:`weldcosim.master.Master` (returning a :class:`~weldcosim.master.RunResult`),
the coupling schemes in :mod:`weldcosim.schemes`, the observers in
:mod:`weldcosim.observers` (and :class:`weldcosim.writers.CSVWriter`,
:class:`weldcosim.events.Events`, :class:`weldcosim.interrupts.StopOnSignal`),
the weld verdict :func:`weldcosim.verdict.judge`, :func:`weldcosim.build.build_all`, the FMU base
class :class:`weldcosim.fmu.Component` (the kit for replacement FMUs, built by
:func:`weldcosim.build.build_component` and checked by
:func:`weldcosim.checkfmu.check_fmu`; ``docs/replacing.md``), the pure laws in
:mod:`weldcosim.laws`, and the exports for other hosts in :mod:`weldcosim.export` (SSP, OSP).
"""
__version__ = "0.1.0"

__all__ = ["__version__"]
