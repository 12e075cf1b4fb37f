"""The limits on what one input may make weldcosim do (the one place they are set).

A small file must not exhaust the machine: each limit is checked up front,
at the cause, and the message names the limit (``docs/errors.md``, "Files
and services we refuse").  The values are far above anything the shipped
scenarios need (the largest shipped seam has a few hundred pieces).
"""
from __future__ import annotations

__all__ = ["MAX_SEAM_PIECES", "MAX_SEAM_LENGTH_M", "MAX_SEAM_FILE_READS", "MAX_MEASURED_POINTS", "MAX_ARCHIVE_MEMBERS",
           "MAX_PLAN_SAMPLES", "MAX_ARCHIVE_BYTES", "MAX_FMU_BYTES", "MAX_CHECKPOINT_BYTES", "DEFAULT_STEP_TIMEOUT"]

from .laws.seam import MAX_LENGTH as MAX_SEAM_LENGTH_M, MAX_PIECES as MAX_SEAM_PIECES
from .laws.placement import MAX_PLAN_SAMPLES

# MAX_SEAM_PIECES: internal pieces (lines, arcs, clothoid steps) of one seam, all its seam files
# together; MAX_SEAM_LENGTH_M [m]: its length.  Both are checked in the seam law itself
# (weldcosim/laws/seam.py, which the FMUs carry), so they are defined there.
# MAX_PLAN_SAMPLES: samples of the seam_standoff plan and placement check of one seam (docs/model.md
# §6.7, §6.8; the spacing grows on longer seams): defined in the law the FMUs carry.
MAX_SEAM_FILE_READS = 256
"""Seam files read for one scenario (pieces that list files that list files multiply)."""
MAX_MEASURED_POINTS = 100_000
"""Points of a measured seam (a CSV): a 10 m seam at 0.1 mm spacing."""
MAX_ARCHIVE_MEMBERS = 10_000
"""Members of an SSP archive (zip)."""
MAX_ARCHIVE_BYTES = 512 * 2**20
"""Uncompressed bytes of an SSP archive, all members together."""
MAX_FMU_BYTES = 512 * 2**20
"""Uncompressed bytes of an FMU (zip), all members together."""
MAX_CHECKPOINT_BYTES = 8 * 2**30
"""Size of a checkpoint file (the recorded rows are its bulk)."""
DEFAULT_STEP_TIMEOUT = 60.0
"""Wall time [s] a macro step may take before the run is ended as hung (``--step-timeout``)."""
