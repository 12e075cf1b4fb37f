"""Sources of the component FMUs.

Each module is a thin FMI adapter over the pure laws in ``weldcosim.laws``.
They are not imported from here: ``build_fmus.py`` copies each one, with
``fmi.py``, ``weldcosim/contract.py`` and ``weldcosim/laws/``, into a package
whose name is unique to the component and the build, so FMUs built from
different versions of the law code run side by side in one process.
Inside that package the imports are relative (``from .laws import arm``).
"""
