"""Generate ``docs/interfaces.md`` from the contract, so the document cannot
drift from the FMUs.  ``python -m weldcosim.docs`` rewrites it; a test checks
that the committed file is what this module produces."""
from __future__ import annotations

import math
import sys
from typing import Sequence

from . import contract, paths
from .safeio import write_text

__all__ = ["DOC", "INTRO", "interfaces_markdown", "main"]

DOC = paths.DOCS_DIR / "interfaces.md" if paths.DOCS_DIR is not None else None
"""The generated file (None when installed: docs/ is not shipped)."""

INTRO = """# Interfaces of the component FMUs

This is the contract a replacement FMU must satisfy (generated from
`weldcosim/contract.py` by `python -m weldcosim.docs`; do not edit by hand).
The built-in FMUs are FMI 2.0 co-simulation FMUs, described here in FMI 2.0's
terms; the same components also build as FMI 3.0 ones (`weldcosim build --fmi 3`,
`docs/hosts.md`), and a replacement may be either (the two mix in one run,
`docs/replacing.md`). A replacement for a role must have
every input and output listed for it, with the same name, causality, type and
unit, and each output must declare (ModelStructure) the dependencies listed
for it (the scenario loader checks this when a scenario names the FMU, see
`weldcosim.scenario.check_contract`; `weldcosim check-fmu` also checks it
live; how to write one: `docs/replacing.md`). It may have more variables. Parameters
are optional for a replacement: those it declares are set from the scenario,
the others are left out.

All quantities are SI: m, rad, s, m/s, rad/s, m2 (= m²), 1/s. Angles are
counter-clockwise in the world frame; frame 1 is the platform frame, with
x₁ along the platform heading and its origin at joint 1 (docs/model.md §1).

## Timing: what a value means after `doStep(t, h)`

- Outputs are values at the end of the step, t + h.
- The **plant** integrates from t to t + h with its inputs held (zero-order
  hold). Its outputs depend on no input: they are states, and `v_P`, `omega_P`
  are the twist the wheels realised over the step just taken. Its integration
  is exact for any h (closed-form unicycle), so its accuracy does not depend
  on the master's step.
- The **sensor** and the two **controllers** are algebraic: their outputs at
  t + h are computed from the inputs set before the step (and, for the sensor
  and the schedule, the time t + h). They are also consistent after a set
  without a step, and in initialization mode (lazy evaluation).
- `ModelStructure/Outputs` lists, for each output, exactly the inputs it
  depends on within a step; a master orders the FMUs from it.

## The default wiring and why (docs/model.md §8.2)

Per macro step the order is **plant → sensor → platform controller →
manipulator controller**, then the plant steps at the next macro step with
the commands just computed. The master derives this order from the
ModelStructure: the plant's outputs depend on no input, and every other FMU
steps after the FMUs that drive its direct-feedthrough inputs.

- The manipulator controller receives `v_P_cmd`, `omega_P_cmd` — the twist the
  platform will apply over the coming step. Eq. (17) cancels the platform's
  motion exactly only then. Feeding it the plant's realised twist (one step
  old) instead makes Case 2 oscillate from H ≈ 9 ms up.
- The platform controller receives the plant's angles and realised twist,
  and the joint rates of the **previous** step (the one **delayed**
  connection). Those joint rates were computed for exactly the twist the
  plant reports as realised, so together they rebuild the wrist's commanded
  velocity consistently. This delay breaks the loop manipulator controller ⇄
  platform controller; without it the master reports an algebraic loop.

| from | to | delayed |
|---|---|---|
"""

def _fmt(v):
    if v.start is None:
        return "(calculated)"
    if v.type == "String":
        text = str(v.start)
        return f"`{text}`" if len(text) <= 40 else f"`{text[:37]}...` (see below)"
    if v.type == "Real":
        deg = f" (= {math.degrees(v.start):.4g}°)" if v.unit == "rad" and v.start else ""
        return f"{v.start:.10g}{deg}"
    return str(v.start)


def interfaces_markdown() -> str:
    """The text of ``docs/interfaces.md``, generated from the contract.

    Returns
    -------
    str
        Markdown.
    """
    lines = [INTRO.rstrip("\n")]
    for a, av, b, bv, d in contract.DEFAULT_CONNECTIONS:
        lines.append(f"| {a}.{av} | {b}.{bv} | {'**yes**' if d else ''} |")
    for role in contract.ROLES.values():
        lines += ["", f"## {role.model_name} (instance `{role.name}`)", "", role.description + ".", "",
                  role.notes, "",
                  "| name | causality | type | unit | default | depends on (within a step) | meaning |",
                  "|---|---|---|---|---|---|---|"]
        for v in role.variables:
            deps = ("—" if v.causality != "output" else (", ".join(v.depends) if v.depends else "nothing"))
            kind = f"{v.causality} (tunable)" if v.variability == "tunable" else v.causality
            lines.append(f"| `{v.name}` | {kind} | {v.type} | {v.unit or ''} | {_fmt(v)} | {deps} | "
                         f"{v.description} |")
        long = [v for v in role.variables if v.type == "String" and len(str(v.start)) > 40]
        for v in long:
            lines += ["", f"Default `{v.name}`:", "", "```json", str(v.start), "```"]
    lines += ["", "## FMI details common to the four built-in FMUs", "",
              "- `needsExecutionTool=\"false\"`, `canHandleVariableCommunicationStepSize=\"true\"`, "
              "`canGetAndSetFMUstate=\"true\"`, `canSerializeFMUstate=\"true\"`; a DefaultExperiment "
              "(0 … 140 s, step 0.01 s).",
              "- UnitDefinitions for every unit used; every Real variable has a unit.",
              "- Parameters: initial exact, variability fixed (set before initialization only), except those "
              "marked tunable: " + ", ".join(f"`{v.name}`" for r in contract.ROLES.values() for v in r.variables
                                              if v.variability == "tunable") + ", settable between steps and "
              "in effect from the next step; a new `v_weld` re-anchors the time law where R is, so the "
              "reference stays continuous (docs/model.md §7.2). The FMU state holds them. A replacement may "
              "declare them fixed or tunable. Inputs: continuous (Real). Outputs: "
              "initial calculated, listed in InitialUnknowns.",
              "- Initialization (docs/model.md §8.6): every input's start value is its consistent initial "
              "value in the paper's Case 1 (`weldcosim export` writes the scenario's own). Before its first "
              "step the platform controller reads the joint rates as 0 (InitialUnknowns list no `dtheta_*`), "
              "so initialization has no loop: a host that iterates it, one that passes once in any order and "
              "one that holds the inputs at their start values all start in the same state.",
              "- An FMU state holds every variable plus the time and the component's internal memory "
              "(e.g. the watchdog's jumps), so get/set state and serialize/deserialize restore everything: "
              "the continuation is bit-identical (tests/test_fmus.py).",
              "- A refused step (fmi2Discard: a non-finite input or output, the seam lost, the watchdog) "
              "leaves the FMU at its last accepted time and state, and its outputs stay readable.",
              "- A non-finite input makes doStep return fmi2Discard with a log message naming the input. "
              "An invalid parameter fails initialization with a log message naming the parameter and what "
              "was expected (pythonfmu can only report this as fmi2Fatal; the scenario loader applies the "
              "same checks, laws/parameters.py, before any FMU runs).",
              "- The Python code of each FMU lives in a package named after the role and a hash of the "
              "code (`wcs_<role>_<hash>`), so FMUs built from different versions run side by side in one "
              "process.",
              "- Hosts that are not Python processes (libcosim's `cosim`, ecos's command line, OMSimulator) "
              "must preload libpython to load pythonfmu binaries (else: `undefined symbol: _Py_NoneStruct`, "
              "or a bare segfault in ecos); `weldcosim doctor` prints the exact lines for this machine, and "
              "docs/hosts.md has each host's commands:", "",
              "  ```bash",
              "  export LD_PRELOAD=$(python3 -c \"import sysconfig, os; print(os.path.join("
              "sysconfig.get_config_var('LIBDIR'), sysconfig.get_config_var('INSTSONAME')))\")",
              "  ```", "",
              "  The FMUs' code needs only the Python standard library (pythonfmu itself is bundled in each "
              "FMU). Python hosts (fmpy, libcosimpy, ecospy) load them as they are; the tests run them under "
              "fmpy's FMU2Slave, fmpy's `simulate_fmu`, libcosim and ecos.", ""]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Rewrite ``docs/interfaces.md`` (``python -m weldcosim.docs``).

    Parameters
    ----------
    argv : sequence of str, optional
        Not used (the command takes no arguments).

    Returns
    -------
    int
        0 written; 2 not running from a source checkout.
    """
    if DOC is None:
        print("error: docs/interfaces.md belongs to a source checkout; run this from one", file=sys.stderr)
        return 2
    DOC.parent.mkdir(exist_ok=True)
    write_text(DOC, interfaces_markdown())
    print(f"wrote {DOC}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
