"""Pure, FMI-free laws of the welding mobile manipulator.

Every module here depends only on the standard library, uses only relative
imports among its siblings and works on plain floats: the FMU builder copies
this package into each FMU under a name unique to the build, and the
monolithic reference simulation calls the same functions.
"""

__all__ = ["arm", "avoidance", "jsontext", "parameters", "placement", "platform", "platform_modes", "schedule", "seam",
           "tracking"]
