"""Changes to a scenario given as text: ``--set KEY=VALUE`` and ``--fmu ROLE=PATH``.

The command line's run, validate and export and a sweep's runs apply them with
:meth:`~weldcosim.scenario.Scenario.with_overrides`.
"""
from __future__ import annotations

import tomllib
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

from .errors import ScenarioError

if TYPE_CHECKING:
    from .loading import Scenario

__all__ = ["parse_set", "parse_fmu", "fmu_changes"]


def parse_set(text: str) -> tuple[str, object]:
    """``KEY=VALUE`` of ``--set``: the value is read as a TOML value, else taken as a string.

    Parameters
    ----------
    text : str
        ``"run.step=0.001"``, ``"components.platform_controller.parameters.mode=singularity_avoidance"``;
        ``"KEY="`` removes the key.

    Returns
    -------
    (key, value) : tuple of (str, object)
        The dotted key and the value (a string when VALUE is not TOML; None: remove the key).

    Raises
    ------
    ScenarioError
        When there is no ``=`` or no key.
    """
    key, eq, value = text.partition("=")
    key = key.strip()
    if not eq or not key:
        raise ScenarioError(f"--set {text!r}: expected KEY=VALUE, e.g. run.step=0.001 (KEY= removes the key)")
    if not value.strip():          # KEY=: remove the key (its default applies, or a replacement lacks it)
        return key, None
    try:
        return key, tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        return key, value.strip()
    except RecursionError:
        raise ScenarioError(f"--set {text[:60]!r}...: the value nests arrays or tables too deep") from None


def parse_fmu(text: str) -> tuple[str, str]:
    """``ROLE=PATH`` of ``--fmu``: the override ``components.<role>.fmu`` (the path made absolute).

    Parameters
    ----------
    text : str
        ``"sensor=my_fmus/RollerSensor.fmu"``.

    Returns
    -------
    (key, path) : tuple of str
        ``"components.sensor.fmu"`` and the absolute path (checked by the scenario loader).

    Raises
    ------
    ScenarioError
        When there is no ``=``, no role or no path.
    """
    role, eq, path = text.partition("=")
    if not eq or not role.strip() or not path.strip():
        raise ScenarioError(f"--fmu {text!r}: expected ROLE=PATH, e.g. sensor=RollerSensor.fmu")
    return f"components.{role.strip()}.fmu", str(Path(path.strip()).resolve())


def fmu_changes(texts: Sequence[str], scenario: Scenario | None = None) -> dict[str, object]:
    """The overrides of ``--fmu ROLE=PATH ...``: ``components.<role>.fmu``, the shipped component removed.

    Parameters
    ----------
    texts : sequence of str
        The ``--fmu`` values.
    scenario : Scenario, optional
        Without it (a sweep, whose runs load their base later), ``components.<role>.component``
        is removed whether it is set or not.

    Returns
    -------
    dict
        Dotted keys and values for :meth:`Scenario.with_overrides`.

    Raises
    ------
    ScenarioError
        For a value that is not ``ROLE=PATH``.
    """
    changes: dict[str, object] = {}
    for key, fmu in map(parse_fmu, texts):
        comp = scenario.components.get(key.split(".")[1]) if scenario is not None else None
        if scenario is None or (comp is not None and comp.component is not None):   # a file replaces a shipped one
            changes[key.rsplit(".", 1)[0] + ".component"] = None
        changes[key] = fmu
    return changes
