"""weldcosim: decentralized motion control of a welding mobile manipulator as
four FMI 2.0 co-simulation FMUs (plant, sensor, manipulator controller,
platform controller) and a co-simulation master on fmpy.

Public API: :func:`weldcosim.scenario.load`, :func:`weldcosim.runner.run_scenario`,
:class:`weldcosim.master.System` and :class:`weldcosim.master.Master`,
:func:`weldcosim.build.build_all`, and the pure laws in :mod:`weldcosim.laws`.
"""
__version__ = "0.1.0"

__all__ = ["__version__"]
