"""Checkpoint and resume: every FMU's serialized state and the master's, saved between macro steps.

:class:`Checkpointer` (an observer) writes a checkpoint file every ``every``
seconds of simulated time: the scenario's tables, the macro step reached,
each FMU's state (``fmi2SerializeFMUstate``) and the SHA-256 of its FMU file,
the master's output buffers and the rows recorded so far.  :func:`resume`
rebuilds the run from it (:func:`checkpoint_state` gives the master's
:class:`~weldcosim.master.ExecutionState`) and continues: after
initialization each FMU is set to its saved state (``fmi2DeSerializeFMUstate``,
``fmi2SetFMUstate``), and the loop goes on from the saved step, so the resumed
results equal an uninterrupted run's bit for bit.  Both go through the
:class:`~weldcosim.unit.Unit` interface, so they run on the in-process fast
path as through the C interface, with the same results.  ``weldcosim run --checkpoint-every T`` and
``weldcosim resume CHECKPOINT`` on the command line (:mod:`weldcosim.resume`).

The file is data only, never code (a pickle would run whatever it holds)::

    weldcosim-checkpoint-2\n
    hmac-sha256 <64 hex digits>\n
    <an .npz archive (numpy, no pickled objects): "meta" (JSON as bytes), "state__<instance>",
     "out__<instance>", "prev__<instance>", "rows">

The HMAC covers the archive and is keyed with a per-user secret,
:func:`user_key` (``<user cache dir>/checkpoint.key``, mode 0600), so
``resume`` refuses a file it did not write for this user unless told
``--trust``; even then the archive is read with ``allow_pickle=False`` and
every key is checked for its type.  A resume loads only FMU files whose
SHA-256 the checkpoint recorded.
"""
from __future__ import annotations

import hashlib
import hmac
import io
import json
import math
import os
import zipfile
import zlib
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.lib import format as npy

from .limits import MAX_CHECKPOINT_BYTES
from .master import ExecutionState
from .observers import Observer, Recorder, interval_steps
from .paths import CHECKPOINT_FILE, user_cache_dir
from .safeio import UnsafePathError, open_nofollow, refuse_symlink, write_bytes
from .scenario import ScenarioError
from .system import MasterError
from .unit import UnitSnapshot

if TYPE_CHECKING:
    from .master import Execution

__all__ = ["Checkpointer", "checkpoint_state", "load_checkpoint", "verify_fmus", "FORMAT", "CHECKPOINT_FILE", "KEY_FILE",
           "user_key", "fmu_sha256"]

FORMAT = "weldcosim-checkpoint-2"
"""The checkpoint file's format tag (its first line)."""
KEY_FILE = "checkpoint.key"
"""The per-user HMAC key, in :func:`weldcosim.paths.user_cache_dir`."""
_KEY_BYTES = 32


def user_key(create: bool = True) -> bytes | None:
    """The per-user secret that authenticates checkpoints (created, mode 0600, on first use).

    Parameters
    ----------
    create : bool
        Create it when missing (a resume does not: without a key nothing verifies).

    Returns
    -------
    bytes or None
        None when it is missing and ``create`` is false.

    Raises
    ------
    ScenarioError
        When the key file is a link, not ours, readable by others, or malformed.
    """
    d = user_cache_dir()
    path = d / KEY_FILE
    try:
        if create:
            d.mkdir(mode=0o700, parents=True, exist_ok=True)
            try:
                fd = open_nofollow(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            except FileExistsError:
                pass
            else:
                with os.fdopen(fd, "wb") as fh:
                    fh.write(os.urandom(_KEY_BYTES).hex().encode() + b"\n")
        try:
            fd = open_nofollow(path, os.O_RDONLY)
        except FileNotFoundError:
            return None
        with os.fdopen(fd, "rb") as fh:
            st = os.fstat(fh.fileno())
            text = fh.read(4 * _KEY_BYTES)
    except UnsafePathError as exc:
        raise ScenarioError(f"checkpoint key {exc}") from None
    except OSError as exc:
        raise ScenarioError(f"checkpoint key {path}: cannot read or create it ({exc.strerror or exc})") from None
    if st.st_uid != os.getuid() or st.st_mode & 0o077:
        raise ScenarioError(f"checkpoint key {path}: expected a file of yours with mode 0600, found mode "
                            f"{st.st_mode & 0o777:o} owned by uid {st.st_uid} (remove it: a new one is made)")
    try:
        key = bytes.fromhex(text.decode().strip())
    except ValueError:
        key = b""
    if len(key) != _KEY_BYTES:
        raise ScenarioError(f"checkpoint key {path}: expected {2 * _KEY_BYTES} hex digits (remove it: a new one "
                            f"is made, and older checkpoints then need --trust)")
    return key


def fmu_sha256(path: str | Path) -> str:
    """SHA-256 of a file, hex.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    str
    """
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class Checkpointer(Observer):
    """Saves a checkpoint every ``every`` seconds of simulated time (overwriting the file).

    Parameters
    ----------
    path : str or Path
        The checkpoint file.
    every : float
        Interval [s], a multiple of the step.
    scenario : dict
        ``{"data", "path", "overrides"}`` of the scenario, so that a resume can rebuild it.
    """

    def __init__(self, path: str | Path, every: float, scenario: dict) -> None:
        self.path, self.every_s, self.scenario = Path(path), every, scenario
        self.saved: list[float] = []

    def prepare(self, execution: "Execution") -> None:
        """Check the interval, the file and that every FMU can serialize its state; hash the FMUs.

        Parameters
        ----------
        execution : Execution
            The run.

        Raises
        ------
        MasterError
            When the interval is not a multiple of the step, the file is a link, the scenario is
            not plain data, or an FMU cannot serialize its state.
        """
        try:
            self.every = self.stepped_every = interval_steps(self.every_s, execution.step)
        except ValueError as exc:
            raise MasterError(f"--checkpoint-every: {exc}") from None
        try:
            refuse_symlink(self.path)
        except OSError as exc:
            raise MasterError(f"--checkpoint-every: {exc}") from None
        for name, inst in execution.system.instances.items():
            if not inst.md.coSimulation.canSerializeFMUstate:
                raise MasterError(f"--checkpoint-every: {name} cannot serialize its FMU state")
        try:
            json.dumps(self.scenario, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise MasterError(f"--checkpoint-every: the scenario is not plain data ({exc})") from None
        self.fmus = {name: {"path": str(inst.path.resolve()), "sha256": fmu_sha256(inst.path)}
                     for name, inst in execution.system.instances.items()}
        self.key = user_key()

    def stepped(self, execution: "Execution", step: int, time: float) -> None:
        """Save a checkpoint every ``every`` steps (not after the last one).

        Parameters
        ----------
        execution : Execution
            The run.
        step : int
            Macro steps completed.
        time : float
            Simulated time reached [s].
        """
        if step % self.every == 0 and step < execution.n_steps:
            self.save(execution, step, time)

    def save(self, execution: "Execution", step: int, time: float) -> None:
        """Write the checkpoint of the run after ``step`` macro steps.

        Parameters
        ----------
        execution : Execution
            The run.
        step : int
            Macro steps completed.
        time : float
            Simulated time reached [s].
        """
        arrays: dict[str, np.ndarray] = {}
        state = execution.save_state()
        for name, saved in state.units.items():
            arrays[f"state__{name}"] = np.frombuffer(saved.state, dtype=np.uint8)
            arrays[f"out__{name}"] = saved.out
            arrays[f"prev__{name}"] = saved.prev
        rec = next((o for o in execution.observers if isinstance(o, Recorder)), None)
        if rec is not None and rec.records is not None:
            arrays["rows"] = np.asarray(rec.records[:rec.rows], dtype=np.float64).copy()
        meta = {"format": FORMAT, "scenario": self.scenario, "step": step, "time": time,
                "n_steps": execution.n_steps, "units": [u.name for u in execution.units], "fmus": self.fmus}
        arrays["meta"] = np.frombuffer(json.dumps(meta, allow_nan=False).encode(), dtype=np.uint8)
        buf = io.BytesIO()
        np.savez(buf, **cast("dict[str, Any]", arrays))      # (numpy's stubs: a key could be allow_pickle)
        payload = buf.getvalue()
        assert self.key is not None             # made in prepare
        mac = hmac.new(self.key, payload, hashlib.sha256).hexdigest()
        write_bytes(self.path, f"{FORMAT}\nhmac-sha256 {mac}\n".encode() + payload, mode=0o600)
        self.saved.append(time)


def _bad(path: Path, key: str, expected: str, found: Any) -> "Exception":
    text = repr(found)
    return ScenarioError(f"{path}: {key}: expected {expected}, found {text[:80]}{'...' if len(text) > 80 else ''}")


def load_checkpoint(path: str | Path, trust: bool = False) -> dict:
    """Read and verify a checkpoint file (data only: nothing in it is executed).

    Parameters
    ----------
    path : str or Path
        Written by :class:`Checkpointer`.
    trust : bool
        Accept a file whose HMAC does not verify with this user's key (``--trust``);
        it is still read as data and checked key by key.

    Returns
    -------
    dict
        ``scenario``, ``step``, ``time``, ``n_steps``, ``units`` (names), ``fmus``
        (name -> path, sha256), ``states`` / ``out`` / ``prev`` (name -> array),
        ``rows`` (array or None), ``verified`` (bool).

    Raises
    ------
    ScenarioError
        Naming the file and the key: unreadable, too large, not a checkpoint, not verified,
        a missing key or one of the wrong type, a step past the end.
    """
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_CHECKPOINT_BYTES:
            raise ScenarioError(f"{path}: {size / 2**30:.1f} GiB: expected a checkpoint of at most "
                                f"MAX_CHECKPOINT_BYTES = {MAX_CHECKPOINT_BYTES / 2**30:g} GiB")
        raw = path.read_bytes()
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read the checkpoint ({exc.strerror or exc})") from None
    first, _, rest = raw.partition(b"\n")
    second, _, payload = rest.partition(b"\n")
    if first != FORMAT.encode():
        raise ScenarioError(f"{path}: not a weldcosim checkpoint (expected the first line {FORMAT}; a "
                            f"checkpoint.pkl of an older version cannot be resumed)")
    tag, _, mac = second.partition(b" ")
    if tag != b"hmac-sha256" or len(mac) != 64:
        raise ScenarioError(f"{path}: cannot read the checkpoint (line 2: expected 'hmac-sha256 <64 hex digits>')")
    key = user_key(create=False)
    verified = key is not None and hmac.compare_digest(hmac.new(key, payload, hashlib.sha256).hexdigest().encode(),
                                                       mac)
    if not verified and not trust:
        raise ScenarioError(f"{path}: the checkpoint does not verify with your key ("
                            f"{'no key yet' if key is None else 'another user, another machine, or changed'}): "
                            f"refusing to resume it; --trust resumes it anyway (its data only is read)")
    try:
        with zipfile.ZipFile(io.BytesIO(payload)) as z:
            total = sum(i.file_size for i in z.infolist())
            for info in z.infolist():       # each array's header before numpy allocates what it claims
                _check_member(path, z, info)
        if total > MAX_CHECKPOINT_BYTES:
            raise ScenarioError(f"{path}: {total / 2**30:.1f} GiB uncompressed: expected at most "
                                f"MAX_CHECKPOINT_BYTES = {MAX_CHECKPOINT_BYTES / 2**30:g} GiB")
        with np.load(io.BytesIO(payload), allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except ScenarioError:
        raise
    except (zipfile.BadZipFile, zlib.error, ValueError, OSError, EOFError, KeyError, RuntimeError,
            NotImplementedError, MemoryError) as exc:
        raise ScenarioError(f"{path}: cannot read the checkpoint (truncated or corrupt: "
                            f"{type(exc).__name__}: {exc})") from None
    return _checked(path, arrays, verified)


def _check_member(path: Path, z: zipfile.ZipFile, info: zipfile.ZipInfo) -> None:
    """An .npy member: no pickled objects, and no more data claimed than the member holds."""
    with z.open(info) as fh:
        version = npy.read_magic(fh)
        shape, _, dtype = (npy.read_array_header_1_0(fh) if version == (1, 0) else npy.read_array_header_2_0(fh))
    if dtype.hasobject:
        raise ScenarioError(f"{path}: {info.filename}: an array of Python objects (a pickle): refused, a "
                            f"checkpoint holds numbers and bytes only")
    if math.prod(shape) * dtype.itemsize > info.file_size:
        raise ScenarioError(f"{path}: {info.filename}: claims {math.prod(shape)} values of {dtype} in "
                            f"{info.file_size} bytes: truncated or corrupt")


def _checked(path: Path, arrays: dict, verified: bool) -> dict:
    """Every key of a checkpoint with its type, or one message naming the file and the key."""
    def array(key, dtype, ndim):
        a = arrays.get(key)
        if a is None:
            raise _bad(path, key, f"an array of {dtype}", "nothing (missing)")
        if a.dtype != np.dtype(dtype) or a.ndim != ndim:
            raise _bad(path, key, f"a {ndim}-D array of {dtype}", f"{a.ndim}-D {a.dtype}")
        return a
    try:
        meta = json.loads(array("meta", "uint8", 1).tobytes().decode())
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise _bad(path, "meta", "JSON text", f"{type(exc).__name__}: {exc}") from None
    if not isinstance(meta, dict):
        raise _bad(path, "meta", "a JSON object", meta)
    if meta.get("format") != FORMAT:
        raise _bad(path, "meta.format", repr(FORMAT), meta.get("format"))

    def field(key, kind, what):
        if key not in meta:
            raise _bad(path, f"meta.{key}", what, "nothing (missing)")
        v = meta[key]
        if not isinstance(v, kind) or isinstance(v, bool):
            raise _bad(path, f"meta.{key}", what, v)
        return v
    sc = field("scenario", dict, "a table with data, path and overrides")
    for k, kind in (("data", dict), ("path", str), ("overrides", dict)):
        if not isinstance(sc.get(k), kind):
            raise _bad(path, f"meta.scenario.{k}", f"a {kind.__name__}", sc.get(k, "nothing (missing)"))
    n_steps = field("n_steps", int, "a whole number of macro steps")
    step = field("step", int, "a whole number of macro steps")
    if not 0 <= step < n_steps:
        raise _bad(path, "meta.step", f"a step from 0 to {n_steps - 1} (the run has {n_steps} steps)", step)
    t = field("time", (int, float), "a time [s]")
    if not math.isfinite(t):
        raise _bad(path, "meta.time", "a finite time [s]", t)
    units = field("units", list, "a list of instance names")
    if not units or not all(isinstance(u, str) for u in units) or len(set(units)) != len(units):
        raise _bad(path, "meta.units", "a list of distinct instance names", units)
    fmus = field("fmus", dict, "a table of instance -> {path, sha256}")
    for u in units:
        f = fmus.get(u)
        if not (isinstance(f, dict) and isinstance(f.get("sha256"), str) and len(f["sha256"]) == 64
                and all(c in "0123456789abcdef" for c in f["sha256"])):
            raise _bad(path, f"meta.fmus.{u}.sha256", "the FMU file's SHA-256 (64 hex digits)", f)
    rows = arrays.get("rows")
    if rows is not None:
        rows = array("rows", "float64", 2)

    def outputs(key):
        # the outputs a run checked before it saved them: the in-process host passes them on unchecked
        a = array(key, "float64", 1)
        if not np.isfinite(a).all():
            raise _bad(path, key, "finite outputs", f"{a.size - int(np.isfinite(a).sum())} NaN or infinite")
        return a
    return {"scenario": sc, "step": step, "time": float(t), "n_steps": n_steps, "units": units, "fmus": fmus,
            "states": {u: array(f"state__{u}", "uint8", 1) for u in units},
            "out": {u: outputs(f"out__{u}") for u in units},
            "prev": {u: outputs(f"prev__{u}") for u in units},
            "rows": rows, "verified": verified, "path": str(path)}


def verify_fmus(checkpoint: dict, instances: dict) -> None:
    """Refuse FMU files the checkpoint did not record (another instance, or a file changed since).

    Parameters
    ----------
    checkpoint : dict
        From :func:`load_checkpoint`.
    instances : dict
        Instance name -> :class:`~weldcosim.system.Instance` of the rebuilt run.

    Raises
    ------
    ScenarioError
        Naming the checkpoint, the FMU and both hashes.
    """
    path = checkpoint["path"]
    if sorted(instances) != sorted(checkpoint["units"]):
        raise ScenarioError(f"{path}: meta.units: expected the run's instances {sorted(instances)}, found "
                            f"{sorted(checkpoint['units'])}")
    for name, inst in instances.items():
        want, found = checkpoint["fmus"][name]["sha256"], fmu_sha256(inst.path)
        if want != found:
            raise ScenarioError(f"{path}: {name}: the FMU {inst.path} has SHA-256 {found}, the checkpoint recorded "
                                f"{want}: it changed since (rebuilt?); refusing to load it into this state")


def checkpoint_state(checkpoint: dict[str, Any]) -> ExecutionState:
    """The master's state of a checkpoint, to continue from (``Master.run(..., initial_state=...)``).

    Parameters
    ----------
    checkpoint : dict
        From :func:`load_checkpoint`.

    Returns
    -------
    ExecutionState
        The master checks it against the run (steps, time, instances, buffer sizes) before any
        FMU is instantiated, naming the checkpoint and the key.
    """
    cp = checkpoint
    return ExecutionState(cp["step"], cp["time"], cp["n_steps"],
                          {u: UnitSnapshot(cp["states"][u].tobytes(), cp["out"][u], cp["prev"][u])
                           for u in cp["units"]},
                          cp["rows"], str(cp.get("path", "checkpoint")))
