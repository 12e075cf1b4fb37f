"""The names the command line offers as choices (``--scheme``, ``--engine``), in a module that imports nothing.

The modules that implement them are heavy (:mod:`weldcosim.schemes` imports fmpy and numpy,
:mod:`weldcosim.sweep.engines` pandas and fmpy: 0.6 s of CPU), and ``weldcosim --help`` needs only
the names; those modules take them from here.
"""
from __future__ import annotations

__all__ = ["GAUSS_SEIDEL", "JACOBI", "SCHEME_NAMES", "ENGINES"]

GAUSS_SEIDEL = "gauss-seidel"
"""The Gauss-Seidel scheme's name (:class:`weldcosim.schemes.GaussSeidel`)."""
JACOBI = "jacobi"
"""The Jacobi scheme's name (:class:`weldcosim.schemes.Jacobi`)."""
SCHEME_NAMES = (GAUSS_SEIDEL, JACOBI)
"""The coupling schemes, in the order of :data:`weldcosim.schemes.SCHEMES` (a test checks it)."""
ENGINES = ("local", "dask")
"""Where the runs of a sweep execute (:mod:`weldcosim.sweep.engines`)."""
