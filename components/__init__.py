"""Sources of the component FMUs (installed as ``weldcosim.components``).

Each module is a thin FMI adapter over the pure laws in ``weldcosim.laws``,
built on :class:`weldcosim.fmu.Component`.  They import absolutely
(``from weldcosim.fmu import Component``, ``from weldcosim.laws import arm``),
so they can be imported and tested like any module.  The FMU builder
(:mod:`weldcosim.build`) copies each one, with ``weldcosim/fmu.py``,
``weldcosim/contract.py`` and ``weldcosim/laws/``, into a package whose name
is unique to the component and the build (``wcs_<role>_<hash>``) and points
its ``weldcosim.`` imports there, so FMUs built from different versions of
the code run side by side in one process.
"""
