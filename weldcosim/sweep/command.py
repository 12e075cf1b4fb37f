"""``weldcosim sweep``: the command line of a sweep (:mod:`weldcosim.sweep.study` does the work)."""
from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path
from typing import Any

from ..scenario import ScenarioError
from ..scenario.overrides import fmu_changes
from .engines import ENGINES, dask_security
from .format import load_sweep

__all__ = ["cmd_sweep"]


def cmd_sweep(args: argparse.Namespace) -> int:
    """``weldcosim sweep``: run a sweep and print where its table is.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``sweep`` options.

    Returns
    -------
    int
        0 every run completed (or stopped where ``[expect_stop]`` says it may), 1 some did not,
        130 interrupted.

    Raises
    ------
    ScenarioError
        For a wrong sweep file (:func:`weldcosim.cli.main` prints it).
    """
    # the study imports pandas and matplotlib (about 1 s): only when the command runs, since the
    # command line registers add_parser at every start
    from .study import run_sweep
    sweep = load_sweep(args.sweep)
    if args.scheduler and args.engine != "dask":
        raise ScenarioError("--scheduler: only with --engine dask")
    tls = (args.tls_ca_file, args.tls_cert, args.tls_key)
    if any(tls) and not args.scheduler:
        raise ScenarioError("--tls-ca-file, --tls-cert, --tls-key: only with --scheduler (a LocalCluster makes "
                            "its own temporary credentials)")
    security = None
    if args.scheduler:
        try:
            security = dask_security(*tls)
        except ImportError:
            raise ScenarioError("--scheduler: needs the 'distributed' package (pip install 'weldcosim[dask]')") from None
        except ValueError as exc:
            raise ScenarioError(str(exc)) from None
    if args.workers is not None and args.workers < 1:
        raise ScenarioError(f"--workers: expected at least 1, found {args.workers}")
    if args.fmu:
        changes = fmu_changes(args.fmu)
        for r in sweep.runs:
            r.overrides = {**r.overrides, **changes}
    out = Path(args.out) if args.out else Path.cwd() / "runs" / sweep.name
    got: list[int] = []

    def stop(signum: int, frame: Any) -> None:
        # SIGTERM and SIGHUP stop the sweep as Ctrl-C does: the runs' processes end, sweep.csv is written
        if not got:
            got.append(signum)
            raise KeyboardInterrupt(signal.Signals(signum).name)
    old = {n: signal.signal(n, stop) for n in (signal.SIGTERM, signal.SIGHUP)}
    try:
        df = run_sweep(sweep, out, args.workers, args.engine, args.scheduler, args.fmu_dir, args.fmi_c,
                       security=security)
    except KeyboardInterrupt:
        return 128 + (got[0] if got else signal.SIGINT)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    finally:
        for n, h in old.items():
            signal.signal(n, h)
    not_done = df[df["status"] != "completed"]
    expected = [sweep.stop_expected(r) and r["status"] == "stopped" for _, r in not_done.iterrows()]
    bad = not_done[[not e for e in expected]]
    for (_, r), e in zip(not_done.iterrows(), expected):
        note = ""
        if e:
            assert sweep.expect_stop is not None     # stop_expected is True only with [expect_stop]
            note = f" (expected: {sweep.expect_stop['key']} > {sweep.expect_stop['above']:g})"
        print(f"run {r['run']}: {r['status']}{note}: {r['reason']}", file=sys.stderr)
    if "stability_limit" in df:
        assert sweep.compare is not None             # the column comes from compare_paths, with [compare]
        by = sweep.compare["by"]
        for key, g in df.groupby("reference_run", sort=False):
            limit = g["stability_limit"].iloc[0]
            print(f"runs {', '.join(map(str, g['run']))}: " + (f"every run completed up to {by} = {limit:g}"
                  if limit == limit else f"none completed at the smallest {by}"))
    print(f"{len(df)} runs, {len(not_done)} not completed"
          + (f" ({len(not_done) - len(bad)} of them stopped as [expect_stop] declares)" if len(bad) < len(not_done)
             else "") + f": {out / 'sweep.csv'}")
    return 0 if bad.empty else 1
