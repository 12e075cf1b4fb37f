"""The shipped scenario files (``*.toml``, measured seams in ``seams/``).

Not code: a package only so that the wheel carries them as
``weldcosim.scenarios``; :mod:`weldcosim.paths` finds them.
"""
