"""The exploration dataset: an HDF5 file of self-supervised trials, and its crash-safe writer.

Layout (format ``"insertkit.dataset"``, version :data:`FORMAT_VERSION`)
------------------------------------------------------------------------
File attributes:
    ``format``, ``format_version``, ``library_version`` (``insertkit.__version__`` of the
    writer), ``config_toml`` (the full :class:`~insertkit.config.Config` as TOML; rebuild it
    with ``validate_config(tomllib.loads(...))``), ``seed`` (the master seed, uint64),
    ``planned_trials`` (how many trials the collection plans), ``created_utc``.

``/trials/000123`` (one group per trial, named by the zero-padded trial index):
    datasets, one row per control tick (N rows):

    ======================  =========  =======  ===========================================
    name                    shape      dtype    meaning
    ======================  =========  =======  ===========================================
    ``time_s``              (N,)       float64  time since the attempt started (s)
    ``commanded_position``  (N, 3)     float32  commanded TCP (peg tip) position, base frame (m)
    ``measured_position``   (N, 3)     float32  measured TCP position, base frame (m)
    ``wrench``              (N, 6)     float32  contact wrench on the peg [Fx, Fy, Fz, Mx, My, Mz]
                                                in the sensor frame about its origin (N, N*m)
    ``phase``               (N,)       int8     descent phase code (insertkit.control.descent)
    ======================  =========  =======  ===========================================

    attributes: ``index`` (int64), ``seed`` (the per-trial seed, uint64), ``d`` (2,) float64
    label: peg minus true hole position in the plane (m); ``steady_wrench`` (6,) float64, the
    quasi-static wrench in the sensor frame (N, N*m), NaN when the contact never settled;
    ``inserted`` (bool); ``settle_time_s`` (float64, NaN when it never settled); ``reason``
    (str: "inserted", "steady", "timeout" or a safety fault code such as "force_limit");
    ``max_force_n`` (float64, the largest |F| seen).

``/summary``: a compound table with one row per trial (index, seed, d, steady_wrench,
inserted, settle_time_s, max_force_n, reason), in completion order. It duplicates the
per-trial attributes so that :func:`read_steady` reads 1200 trials in milliseconds
instead of opening 1200 groups; the groups remain the source of truth and the table is
rebuilt from them whenever the two disagree.

Storage choices: the time series are float32 (7 significant digits: 4 nm at 0.1 m,
4 uN at 30 N, far below the sensor noise of 0.05 N and the robot's 30 um repeatability),
except ``time_s`` (float64: it compresses to almost nothing). Every time series is
chunked along time, shuffled, gzip level 4 and Fletcher-32 checksummed, so a corrupt
chunk is reported instead of read silently. Labels and steady wrenches (the learning
data) stay float64.

Crash safety
------------
Only one process writes (the parent of a collection; :class:`DatasetWriter` holds an
exclusive ``flock`` on ``<file>.lock``). Each trial is written, then the file is flushed,
so a finished trial is on disk before the next one starts. A SIGKILL *during* an HDF5
flush can still leave the file torn (measured: about one kill in 60 when the writer does
nothing but write, e.g. "addr overflow ... eoa"), so every trial is also written
atomically (tmp file + ``os.replace``) into a journal directory ``<file>.journal/``
*before* it goes into the main file. The journal holds every trial written since it was
started (plus ``base.h5``, a copy of the main file taken when the journal started on a
non-empty file) and a ``dirty`` marker that exists exactly while the main file may be
mid-write. A writer that finds ``dirty`` (the previous writer was killed) rebuilds the
main file from ``base.h5`` + the journal + whatever intact trials the old main file
still holds, into a temporary file moved over the old one with ``os.replace``. The
journal is removed when the dataset holds all its planned trials and is closed cleanly.
The superblock stays at the 'earliest' format (no libver='latest' status flags that make
a crashed file refuse to open).
"""

from __future__ import annotations

import datetime as _dt
import errno
import json
import math
import os
import shutil
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np
from numpy.typing import NDArray

import insertkit
from insertkit.config import Config, validate_config
from insertkit.errors import ConfigError, DataError

try:  # POSIX advisory locks; without them (Windows) only HDF5's own locking protects the file
    import fcntl
except ImportError:  # pragma: no cover - not on the supported platforms
    fcntl = None  # type: ignore[assignment]

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "TIMESERIES",
    "DatasetWriter",
    "SteadyData",
    "TrialRecord",
    "journal_path",
    "read_steady",
    "read_trial",
]

FORMAT = "insertkit.dataset"
FORMAT_VERSION = 1
JOURNAL_FORMAT = "insertkit.dataset-journal"

#: Stored time series: name -> (shape of one row, stored dtype).
TIMESERIES: dict[str, tuple[tuple[int, ...], np.dtype]] = {
    "time_s": ((), np.dtype(np.float64)),
    "commanded_position": ((3,), np.dtype(np.float32)),
    "measured_position": ((3,), np.dtype(np.float32)),
    "wrench": ((6,), np.dtype(np.float32)),
    "phase": ((), np.dtype(np.int8)),
}

_SUMMARY_DTYPE = np.dtype(
    [
        ("index", "<i8"),
        ("seed", "<u8"),
        ("d", "<f8", (2,)),
        ("steady_wrench", "<f8", (6,)),
        ("inserted", "?"),
        ("settle_time_s", "<f8"),
        ("max_force_n", "<f8"),
        ("reason", h5py.string_dtype()),
    ]
)
_TRIAL_ATTRS = ("index", "seed", "d", "steady_wrench", "inserted", "settle_time_s", "reason", "max_force_n")
_CHUNK_ROWS = 4096  # 30 s at 280 Hz is 8400 rows: two or three chunks per series
_LIBVER = ("earliest", "v110")  # never 'latest': no superblock v3 status flags after a crash
_UINT64_MAX = 2**64 - 1


# --------------------------------------------------------------------------- records


@dataclass(eq=False)
class TrialRecord:
    """One exploration trial: its label, outcome and full time series.

    Attributes:
        index: trial index within the collection (>= 0).
        seed: the per-trial seed (uint64) from which all of the trial's randomness comes.
        d: (2,) misalignment label, peg minus true hole position in the plane (m).
        steady_wrench: (6,) quasi-static contact wrench [Fx, Fy, Fz, Mx, My, Mz] on the
            peg, sensor frame (N, N*m); NaN when the contact never settled.
        inserted: whether the peg went into the hole.
        settle_time_s: when the steady-state detector fired (s since the attempt
            started); NaN when it never settled.
        reason: why the attempt ended ("inserted", "steady", "timeout", or a fault code).
        max_force_n: the largest contact force magnitude |F| seen (N).
        timeseries: the per-tick series named in :data:`TIMESERIES` (all of N rows).
    """

    index: int
    seed: int
    d: NDArray[np.float64]
    steady_wrench: NDArray[np.float64]
    inserted: bool
    settle_time_s: float
    reason: str
    max_force_n: float
    timeseries: dict[str, NDArray[Any]] = field(default_factory=dict, repr=False)

    def normalized(self) -> TrialRecord:
        """A validated copy in the stored dtypes (what :func:`read_trial` returns).

        ``None`` for ``steady_wrench`` or ``settle_time_s`` becomes NaN.

        Raises:
            DataError: naming the trial and the field that is malformed.
        """
        who = f"trial {self.index!r}"
        index = _as_int(self.index, f"{who}: index", 0, 2**63 - 1)
        who = f"trial {index}"
        seed = _as_int(self.seed, f"{who}: seed", 0, _UINT64_MAX)
        d = np.asarray(self.d, dtype=np.float64)
        if d.shape != (2,) or not np.all(np.isfinite(d)):
            raise DataError(f"{who}: d must be 2 finite numbers (m), got {self.d!r}")
        sw = np.full(6, np.nan) if self.steady_wrench is None else np.asarray(self.steady_wrench, dtype=np.float64)
        if sw.shape != (6,):
            raise DataError(f"{who}: steady_wrench must have shape (6,), got {sw.shape}")
        settle = math.nan if self.settle_time_s is None else float(self.settle_time_s)
        if not isinstance(self.reason, str) or not self.reason:
            raise DataError(f"{who}: reason must be a non-empty string, got {self.reason!r}")
        ts: dict[str, NDArray[Any]] = {}
        missing = sorted(set(TIMESERIES) - set(self.timeseries))
        extra = sorted(set(self.timeseries) - set(TIMESERIES))
        if missing or extra:
            raise DataError(f"{who}: timeseries must have exactly {list(TIMESERIES)}; missing {missing}, unknown {extra}")
        n = None
        for name, (shape, dtype) in TIMESERIES.items():
            arr = np.asarray(self.timeseries[name])
            if arr.ndim != 1 + len(shape) or arr.shape[1:] != shape:
                raise DataError(f"{who}: timeseries[{name!r}] has shape {arr.shape}, expected (N, {', '.join(map(str, shape))})".replace(", )", ")"))
            if n is None:
                n = arr.shape[0]
            elif arr.shape[0] != n:
                raise DataError(f"{who}: timeseries[{name!r}] has {arr.shape[0]} rows, time_s has {n}")
            ts[name] = np.ascontiguousarray(arr, dtype=dtype)
        return TrialRecord(
            index=index,
            seed=seed,
            d=d,
            steady_wrench=sw,
            inserted=bool(self.inserted),
            settle_time_s=settle,
            reason=self.reason,
            max_force_n=float(self.max_force_n),
            timeseries=ts,
        )

    def same_as(self, other: TrialRecord) -> bool:
        """Bit-for-bit equality of every field and series (NaN equals NaN)."""
        a, b = self.normalized(), other.normalized()
        scalars = ("index", "seed", "inserted", "reason")
        if any(getattr(a, k) != getattr(b, k) for k in scalars):
            return False
        floats = [(a.d, b.d), (a.steady_wrench, b.steady_wrench), (a.settle_time_s, b.settle_time_s), (a.max_force_n, b.max_force_n)]
        floats += [(a.timeseries[k], b.timeseries[k]) for k in TIMESERIES]
        return all(np.array_equal(x, y, equal_nan=np.asarray(x).dtype.kind == "f") for x, y in floats)


def _as_int(value: Any, name: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise DataError(f"{name} must be an integer, got {value!r}")
    v = int(value)
    if not lo <= v <= hi:
        raise DataError(f"{name} must be in [{lo}, {hi}], got {v}")
    return v


@dataclass(frozen=True)
class SteadyData:
    """The steady-state table of a dataset, one row per trial, sorted by trial index.

    Attributes:
        wrench: (N, 6) steady contact wrench, sensor frame (N, N*m); NaN rows never settled.
        d: (N, 2) misalignment labels, peg minus hole (m).
        inserted: (N,) bool.
        settle_time_s: (N,) settle times (s), NaN when never settled.
        reason: (N,) str, why each attempt ended.
        index: (N,) int64 trial indices (ascending, unique).
        max_force_n: (N,) largest contact force per trial (N).
        trial_seed: (N,) uint64 per-trial seeds.
        config: the configuration the data were collected with.
        seed: the master seed.
        planned_trials: how many trials the collection plans (>= N when incomplete).
        attrs: every file attribute, as Python values.
        path: the file read.
    """

    wrench: NDArray[np.float64]
    d: NDArray[np.float64]
    inserted: NDArray[np.bool_]
    settle_time_s: NDArray[np.float64]
    reason: NDArray[np.str_]
    index: NDArray[np.int64]
    max_force_n: NDArray[np.float64]
    trial_seed: NDArray[np.uint64]
    config: Config
    seed: int
    planned_trials: int
    attrs: dict[str, Any]
    path: Path

    def __len__(self) -> int:
        return int(self.index.shape[0])

    @property
    def complete(self) -> bool:
        """Whether every planned trial 0..planned_trials-1 is present."""
        return len(self) == self.planned_trials and bool(np.all(self.index == np.arange(self.planned_trials)))


# --------------------------------------------------------------------------- low-level I/O


def journal_path(path: str | Path) -> Path:
    """The journal directory of dataset ``path``: ``<path>.journal``."""
    p = Path(path)
    return p.with_name(p.name + ".journal")


def _lock_path(path: Path) -> Path:
    return path.with_name(path.name + ".lock")


def _trial_name(index: int) -> str:
    return f"{index:06d}"


def _repair_hint(path: Path) -> str:
    j = journal_path(path)
    if (j / "meta.json").exists():
        return (
            f"; it was being written by an interrupted collection: run the same `insertkit collect` "
            f"command again to repair it from {j}"
        )
    return ""


def _open_h5(path: Path, mode: str = "r") -> h5py.File:
    """Open ``path`` as HDF5, turning every way it can fail into a DataError naming the file."""
    if not path.exists():
        raise DataError(f"dataset file not found: {path}{_repair_hint(path)}")
    if path.is_dir():
        raise DataError(f"{path} is a directory, not an insertkit dataset (HDF5 file)")
    if path.stat().st_size == 0:
        raise DataError(f"{path} is empty (0 bytes), not an insertkit dataset{_repair_hint(path)}")
    try:
        is_h5 = h5py.is_hdf5(path)
    except OSError as exc:
        raise DataError(f"cannot read {path}: {exc}") from None
    if not is_h5:
        raise DataError(f"{path} is not an HDF5 file (no HDF5 signature), so not an insertkit dataset")
    try:
        return h5py.File(path, mode, libver=_LIBVER) if mode != "r" else h5py.File(path, "r")
    except OSError as exc:
        msg = str(exc)
        if "unable to lock file" in msg.lower() or getattr(exc, "errno", None) in (errno.EAGAIN, errno.EWOULDBLOCK):
            raise DataError(f"{path} is open for writing in another process (a running collect?)") from None
        if "truncated" in msg:
            raise DataError(f"{path} is truncated ({msg}){_repair_hint(path)}") from None
        raise DataError(f"{path} is corrupt or unreadable as HDF5 ({msg}){_repair_hint(path)}") from None


def _attr_py(value: Any) -> Any:
    """An HDF5 attribute value as a plain Python value (for SteadyData.attrs)."""
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def _check_header(f: h5py.File, path: Path) -> dict[str, Any]:
    """Validate the format attributes; return all file attributes as Python values."""
    try:
        attrs = {k: _attr_py(f.attrs[k]) for k in f.attrs}
    except (OSError, RuntimeError, KeyError) as exc:
        raise DataError(f"{path}: cannot read the file attributes ({exc}){_repair_hint(path)}") from None
    fmt = attrs.get("format")
    if fmt != FORMAT:
        what = "no 'format' attribute" if fmt is None else f"format attribute {fmt!r}"
        raise DataError(f"{path} is not an insertkit dataset ({what}; expected {FORMAT!r})")
    ver = attrs.get("format_version")
    if ver != FORMAT_VERSION:
        raise DataError(f"{path} has dataset format version {ver!r}; this insertkit reads version {FORMAT_VERSION}")
    for key in ("config_toml", "seed", "planned_trials", "library_version"):
        if key not in attrs:
            raise DataError(f"{path}: the file attribute {key!r} is missing{_repair_hint(path)}")
    return attrs


def _parse_config(text: str, where: str) -> Config:
    try:
        return validate_config(tomllib.loads(text))
    except (tomllib.TOMLDecodeError, ConfigError) as exc:
        raise DataError(f"{where}: the stored config is not valid for this insertkit ({exc})") from None


def _write_header(f: h5py.File, *, config_toml: str, seed: int, planned: int, library_version: str, created: str) -> None:
    f.attrs["format"] = FORMAT
    f.attrs["format_version"] = np.int64(FORMAT_VERSION)
    f.attrs["library_version"] = library_version
    f.attrs["config_toml"] = config_toml
    f.attrs["seed"] = np.uint64(seed)
    f.attrs["planned_trials"] = np.int64(planned)
    f.attrs["created_utc"] = created
    f.require_group("trials")
    if "summary" not in f:
        f.create_dataset("summary", shape=(0,), maxshape=(None,), dtype=_SUMMARY_DTYPE, chunks=(256,))


def _write_group(parent: h5py.Group, rec: TrialRecord, *, compress: bool = True) -> None:
    """Write one normalized record as group ``parent/<index>`` (see module docstring).

    ``compress=False`` (journal entries, which are transient) skips gzip, the costly part.
    """
    g = parent.create_group(_trial_name(rec.index))
    for name, (shape, _dtype) in TIMESERIES.items():
        arr = rec.timeseries[name]
        n = arr.shape[0]
        if n == 0:
            g.create_dataset(name, data=arr)  # an empty chunked dataset cannot be created
        else:
            g.create_dataset(
                name,
                data=arr,
                chunks=(min(n, _CHUNK_ROWS), *shape),
                compression="gzip" if compress else None,
                compression_opts=4 if compress else None,
                shuffle=compress,
                fletcher32=True,
            )
    a = g.attrs
    a["index"] = np.int64(rec.index)
    a["seed"] = np.uint64(rec.seed)
    a["d"] = rec.d
    a["steady_wrench"] = rec.steady_wrench
    a["inserted"] = np.bool_(rec.inserted)
    a["settle_time_s"] = np.float64(rec.settle_time_s)
    a["reason"] = rec.reason
    a["max_force_n"] = np.float64(rec.max_force_n)


def _summary_row(rec: TrialRecord) -> np.ndarray:
    row = np.zeros(1, dtype=_SUMMARY_DTYPE)
    row["index"], row["seed"], row["d"], row["steady_wrench"] = rec.index, rec.seed, rec.d, rec.steady_wrench
    row["inserted"], row["settle_time_s"], row["max_force_n"] = rec.inserted, rec.settle_time_s, rec.max_force_n
    row["reason"] = rec.reason
    return row


def _append_summary(f: h5py.File, rows: np.ndarray) -> None:
    ds = f["summary"]
    n = ds.shape[0]
    ds.resize((n + rows.shape[0],))
    ds[n:] = rows


def _read_group_meta(g: h5py.Group, name: str) -> dict[str, Any]:
    """The attributes of a trial group; KeyError when incomplete."""
    a = g.attrs
    meta = {k: a[k] for k in _TRIAL_ATTRS}
    if int(meta["index"]) != int(name) or any(k not in g for k in TIMESERIES):
        raise KeyError(name)
    return meta


def _read_group(g: h5py.Group, name: str) -> TrialRecord:
    """Read and validate a whole trial group (raises on anything missing or corrupt)."""
    m = _read_group_meta(g, name)
    reason = m["reason"]
    rec = TrialRecord(
        index=int(m["index"]),
        seed=int(m["seed"]),
        d=np.asarray(m["d"], dtype=np.float64),
        steady_wrench=np.asarray(m["steady_wrench"], dtype=np.float64),
        inserted=bool(m["inserted"]),
        settle_time_s=float(m["settle_time_s"]),
        reason=reason.decode() if isinstance(reason, bytes) else str(reason),
        max_force_n=float(m["max_force_n"]),
        timeseries={k: g[k][()] for k in TIMESERIES},
    )
    return rec.normalized()


def _summary_from_groups(trials: h5py.Group) -> np.ndarray:
    """Rebuild the summary table from the groups' attributes, skipping incomplete groups."""
    rows = []
    for name in trials:
        try:
            m = _read_group_meta(trials[name], name)
        except (KeyError, OSError, RuntimeError, ValueError):
            continue  # a group torn by a kill mid-write: not a finished trial
        reason = m["reason"]
        rows.append(
            (
                int(m["index"]),
                int(m["seed"]),
                np.asarray(m["d"], dtype=np.float64),
                np.asarray(m["steady_wrench"], dtype=np.float64),
                bool(m["inserted"]),
                float(m["settle_time_s"]),
                float(m["max_force_n"]),
                reason.decode() if isinstance(reason, bytes) else str(reason),
            )
        )
    return np.array(rows, dtype=_SUMMARY_DTYPE) if rows else np.zeros(0, dtype=_SUMMARY_DTYPE)


def _load_summary(f: h5py.File, path: Path, *, verify: bool = False) -> np.ndarray:
    """The summary rows sorted by index, checked against the groups (rebuilt when they differ).

    ``verify`` (after a writer was killed) also opens every listed trial's group and checks
    its attributes and series lengths, and reads the last-written trial in full: a kill during
    an HDF5 flush can leave a trial listed whose group is torn. Raises DataError then.
    """
    try:
        trials = f["trials"]
        names = list(trials.keys())
    except (KeyError, OSError, RuntimeError) as exc:
        raise DataError(f"{path}: cannot read the trial index ({exc}){_repair_hint(path)}") from None
    try:
        table = f["summary"][()] if "summary" in f else None
    except (OSError, RuntimeError):
        table = None  # a torn summary: rebuilt from the groups below
    if table is None or table.shape[0] != len(names) or set(table["index"].tolist()) != {int(n) for n in names}:
        table = _summary_from_groups(trials)  # stale or torn summary: the groups decide
    if verify:
        for k, i in enumerate(table["index"].tolist()):
            name = _trial_name(int(i))
            try:
                g = trials[name]
                meta = _read_group_meta(g, name)
                lengths = {g[ts].shape[0] for ts in TIMESERIES}
                if len(lengths) != 1 or not np.array_equal(np.asarray(meta["d"]), table["d"][k]):
                    raise ValueError("inconsistent")
                if k == table.shape[0] - 1:
                    _read_group(g, name)  # the trial written last: data and checksums too
            except (KeyError, OSError, RuntimeError, ValueError) as exc:
                raise DataError(
                    f"{path} was left mid-write by a killed collection and trial {i} is torn ({exc})"
                    f"{_repair_hint(path)} (every finished trial is kept there)"
                ) from None
    return np.sort(table, order="index")


# --------------------------------------------------------------------------- readers


def read_steady(path: str | Path) -> SteadyData:
    """Read the steady-state table of every trial of dataset ``path``, sorted by trial index.

    Reads the summary table (one compound dataset), so 1200 trials take milliseconds. If the
    file's journal says its writer was killed (``<file>.journal/dirty``), every trial is also
    checked (about 0.3 ms each), so a trial torn by the kill is reported, never returned.

    Raises:
        DataError: the file is missing, empty, truncated, not HDF5, not an insertkit
            dataset, of another format version, or its stored config is invalid.
    """
    p = Path(path)
    with _open_h5(p) as f:
        attrs = _check_header(f, p)
        table = _load_summary(f, p, verify=(journal_path(p) / "dirty").exists())
    config = _parse_config(str(attrs["config_toml"]), str(p))
    reason = np.array([r.decode() if isinstance(r, bytes) else str(r) for r in table["reason"]], dtype=str)
    return SteadyData(
        wrench=np.ascontiguousarray(table["steady_wrench"], dtype=np.float64),
        d=np.ascontiguousarray(table["d"], dtype=np.float64),
        inserted=table["inserted"].astype(bool),
        settle_time_s=table["settle_time_s"].astype(np.float64),
        reason=reason,
        index=table["index"].astype(np.int64),
        max_force_n=table["max_force_n"].astype(np.float64),
        trial_seed=table["seed"].astype(np.uint64),
        config=config,
        seed=int(attrs["seed"]),
        planned_trials=int(attrs["planned_trials"]),
        attrs=attrs,
        path=p,
    )


def read_trial(path: str | Path, index: int) -> TrialRecord:
    """Read trial ``index`` of dataset ``path`` with its full time series.

    Raises:
        DataError: the file is not a readable insertkit dataset, it has no trial
            ``index``, or that trial is incomplete or fails its checksums.
    """
    p = Path(path)
    with _open_h5(p) as f:
        _check_header(f, p)
        name = _trial_name(int(index))
        listed = False
        try:
            listed = name in f["trials"]
            g = f["trials"][name]
        except (KeyError, OSError, RuntimeError) as exc:
            if not listed:
                raise DataError(f"{p} has no trial {index}") from None
            raise DataError(f"{p}: trial {index} is torn ({exc}){_repair_hint(p)}") from None
        try:
            return _read_group(g, name)
        except (KeyError, OSError, RuntimeError, ValueError) as exc:
            raise DataError(f"{p}: trial {index} is incomplete or corrupt ({exc}){_repair_hint(p)}") from None


def _iter_file_trials(path: Path, skip: set[int]) -> Iterator[TrialRecord]:
    """Every intact trial of an HDF5 file not in ``skip``; silently passes over broken ones."""
    try:
        f = h5py.File(path, "r")
    except Exception:  # noqa: BLE001 - salvage: an unreadable file holds nothing we can use
        return
    with f:
        try:
            names = list(f["trials"].keys())
        except Exception:  # noqa: BLE001
            return
        for name in names:
            try:
                if int(name) in skip:
                    continue
                yield _read_group(f["trials"][name], name)
            except Exception:  # noqa: BLE001 - a torn group: not a finished trial
                continue


# --------------------------------------------------------------------------- writer


def _fsync_path(p: Path) -> None:
    fd = os.open(p, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _atomic_write_text(p: Path, text: str) -> None:
    tmp = p.with_name(p.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    _fsync_path(tmp)
    os.replace(tmp, p)


#: Config sections that act only after collection (training, the insertion loop, the camera
#: of the evaluation): changing them does not change a trial, so a dataset still resumes.
_NOT_TRIAL_SECTIONS = ("model", "insertion", "camera")


def _trial_identity(config: Config) -> dict[str, Any]:
    """The part of a config that decides a trial's result (without seed and trial count)."""
    d = config.model_dump(mode="json")
    for key in (*_NOT_TRIAL_SECTIONS, "seed"):
        d.pop(key, None)
    d["exploration"].pop("trials", None)
    return d


def _config_diff(a: dict[str, Any], b: dict[str, Any], limit: int = 4) -> list[str]:
    """'name: file X, now Y' for the fields that differ between two config dicts (at most ``limit``)."""

    def flat(d: Any, prefix: str = "") -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in d.items():
            if isinstance(v, dict):
                out.update(flat(v, f"{prefix}{k}."))
            else:
                out[f"{prefix}{k}"] = v
        return out

    fa, fb = flat(a), flat(b)
    diff = [f"{k}: file {fa.get(k)!r}, now {fb.get(k)!r}" for k in sorted(set(fa) | set(fb)) if fa.get(k) != fb.get(k)]
    return diff[:limit] + ([f"... {len(diff) - limit} more"] if len(diff) > limit else [])


class DatasetWriter:
    """The single, crash-safe writer of an exploration dataset (create, or open to resume).

    Opening never modifies the file: the main file is created (or opened for writing)
    at the first :meth:`append`. On opening, an existing file or journal must match
    ``seed``, the library version and every config section that decides a trial's result
    (all but ``exploration.trials``, ``seed`` and the post-collection sections ``model``,
    ``insertion`` and ``camera``); a journal left ``dirty`` by a killed writer is replayed first (see the
    module docstring). Use as a context manager, or call :meth:`close`.

    Args:
        path: the dataset file (HDF5).
        config: the configuration of the collection (stored as TOML).
        seed: the master seed (0 <= seed < 2**64).
        planned_trials: how many trials the dataset will hold (indices 0..planned-1).
        overwrite: delete an existing file and journal first. Without it an existing
            dataset is only ever added to.
        journal: keep the per-trial journal (turn off only for throw-away files).

    Raises:
        DataError: the file exists and is not a (readable) insertkit dataset, or it was
            collected with another config, seed or library version, or it already holds
            trials with an index >= ``planned_trials``, or another process is writing it.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        config: Config,
        seed: int,
        planned_trials: int,
        overwrite: bool = False,
        journal: bool = True,
    ) -> None:
        self.path = Path(path)
        self.config = config
        self.seed = _as_int(seed, "seed", 0, _UINT64_MAX)
        self.planned_trials = _as_int(planned_trials, "planned_trials", 1, 2**63 - 1)
        self.use_journal = journal
        self.repair_note: str | None = None
        self._config_toml = config.to_toml()
        self._library_version = insertkit.__version__
        self._created = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        self._journal = journal_path(self.path)
        self._h5: h5py.File | None = None
        self._completed: set[int] = set()
        self._file_planned: int | None = None
        self._main_ok = True  # False after a failed main write: keep the journal dirty
        self._closed = False
        self._lock_fd: int | None = None

        if not self.path.parent.is_dir():
            raise DataError(f"cannot write {self.path}: the directory {self.path.parent} does not exist")
        self._acquire_lock()
        try:
            self._open_existing(overwrite)
        except BaseException:
            self._release_lock(unlink=False)
            raise

    # -- public -------------------------------------------------------------------

    def completed_indices(self) -> set[int]:
        """Indices of the trials already in the dataset (a copy)."""
        return set(self._completed)

    @property
    def complete(self) -> bool:
        """Whether every index 0..planned_trials-1 is in the dataset."""
        return len(self._completed) == self.planned_trials and all(i < self.planned_trials for i in self._completed)

    def append(self, record: TrialRecord) -> None:
        """Add one finished trial: journal entry first, then the main file, then flush.

        Raises:
            DataError: the record is malformed, its index is already in the dataset or
                outside 0..planned_trials-1.
        """
        if self._closed:
            raise DataError(f"{self.path}: the writer is closed")
        if not self._main_ok:
            raise DataError(f"{self.path}: an earlier write failed; open the dataset again to repair it from its journal")
        rec = record.normalized()
        if rec.index in self._completed:
            raise DataError(f"{self.path} already holds trial {rec.index}; a trial is never written twice")
        if rec.index >= self.planned_trials:
            raise DataError(f"trial {rec.index} is outside the planned 0..{self.planned_trials - 1} of {self.path}")
        self._open_for_writing()
        if self.use_journal:
            self._write_journal_entry(rec)
        assert self._h5 is not None
        try:
            _write_group(self._h5["trials"], rec)
            _append_summary(self._h5, _summary_row(rec))
            self._h5.flush()
        except BaseException:
            self._main_ok = False  # the main file may hold a partial group: replay on next open
            raise
        self._completed.add(rec.index)

    def close(self) -> None:
        """Flush and close; remove the journal if the dataset is complete. Idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            if self._main_ok and self._file_planned is not None and self._file_planned != self.planned_trials:
                self._open_for_writing()  # only the planned count changed: rewrite that attribute
            if self._h5 is not None:
                if self._main_ok:
                    self._h5.attrs["planned_trials"] = np.int64(self.planned_trials)
                    self._h5.flush()
                self._h5.close()
                self._h5 = None
                if self._main_ok:
                    _fsync_path(self.path)
            if self._main_ok and self._journal.exists():
                if self.complete:
                    shutil.rmtree(self._journal)
                else:
                    (self._journal / "dirty").unlink(missing_ok=True)
        finally:
            self._release_lock(unlink=True)

    def __enter__(self) -> DatasetWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- locking ------------------------------------------------------------------

    def _acquire_lock(self) -> None:
        if fcntl is None:  # pragma: no cover
            return
        lp = _lock_path(self.path)
        while True:
            fd = os.open(lp, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                os.close(fd)
                if exc.errno in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                    raise DataError(f"{self.path} is being written by another process (lock {lp} is held)") from None
                return  # a filesystem without flock (some NFS): only HDF5's own file lock remains
            # The previous holder may have unlinked the lock file after we opened it.
            try:
                same = os.fstat(fd).st_ino == os.stat(lp).st_ino
            except FileNotFoundError:
                same = False
            if same:
                self._lock_fd = fd
                return
            os.close(fd)

    def _release_lock(self, *, unlink: bool) -> None:
        if self._lock_fd is None:
            return
        if unlink:
            _lock_path(self.path).unlink(missing_ok=True)  # safe: we still hold the lock
        os.close(self._lock_fd)
        self._lock_fd = None

    # -- opening and repair --------------------------------------------------------

    def _check_same(self, where: str, config_toml: str, seed: int, library_version: str) -> None:
        if seed != self.seed:
            raise DataError(
                f"{where} was collected with seed {seed}, not {self.seed}; resume with --seed {seed}, "
                "write to another --out, or pass --overwrite to discard it"
            )
        if library_version != self._library_version:
            raise DataError(
                f"{where} was collected by insertkit {library_version}, this is {self._library_version}; "
                "results could differ, so it is not resumed: write to another --out or pass --overwrite"
            )
        theirs = _parse_config(config_toml, where)
        diff = _config_diff(_trial_identity(theirs), _trial_identity(self.config))
        if diff:
            raise DataError(
                f"{where} was collected with a different config ({'; '.join(diff)}); use the same config, "
                "write to another --out, or pass --overwrite to discard it"
            )

    def _open_existing(self, overwrite: bool) -> None:
        j = self._journal
        for stale in (self.path.with_name(self.path.name + ".rebuild-tmp"),):
            stale.unlink(missing_ok=True)  # a rebuild killed before its os.replace
        if overwrite:
            if self.path.is_dir():
                raise DataError(f"{self.path} is a directory; --overwrite only replaces files")
            self.path.unlink(missing_ok=True)
            shutil.rmtree(j, ignore_errors=True)
        if j.exists() and not (j / "meta.json").exists():
            shutil.rmtree(j)  # a journal killed while starting: it holds only copies, the main file is untouched
        if (j / "meta.json").exists():
            meta = self._read_meta()
            self._check_same(f"{self.path} (journal {j})", meta["config_toml"], int(meta["seed"]), meta["library_version"])
            self._file_planned = int(meta["planned_trials"])
            self._created = meta.get("created_utc", self._created)
            healthy = False
            if not (j / "dirty").exists() and self.path.exists():
                try:
                    with _open_h5(self.path) as f:
                        _check_header(f, self.path)
                        self._completed = {int(i) for i in _load_summary(f, self.path)["index"]}
                    healthy = True
                except DataError:
                    healthy = False
            if not healthy:
                self._rebuild(meta)
        elif self.path.exists():
            with _open_h5(self.path) as f:
                attrs = _check_header(f, self.path)
                table = _load_summary(f, self.path)
            self._check_same(str(self.path), str(attrs["config_toml"]), int(attrs["seed"]), str(attrs["library_version"]))
            self._file_planned = int(attrs["planned_trials"])
            self._created = str(attrs.get("created_utc", self._created))
            self._completed = {int(i) for i in table["index"]}
        too_big = sorted(i for i in self._completed if i >= self.planned_trials)
        if too_big:
            raise DataError(
                f"{self.path} already holds {len(self._completed)} trials, up to index {too_big[-1]}; "
                f"ask for at least {too_big[-1] + 1} trials, or write to another --out"
            )

    def _read_meta(self) -> dict[str, Any]:
        mp = self._journal / "meta.json"
        try:
            meta = json.loads(mp.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise DataError(f"cannot read the journal {mp}: {exc}") from None
        if not isinstance(meta, dict) or meta.get("format") != JOURNAL_FORMAT or meta.get("format_version") != FORMAT_VERSION:
            raise DataError(f"{mp} is not an insertkit dataset journal of version {FORMAT_VERSION}")
        return meta

    def _rebuild(self, meta: dict[str, Any]) -> None:
        """Replay base.h5 + journal entries (+ intact trials of the old file) into a new main file."""
        j = self._journal
        tmp = self.path.with_name(self.path.name + ".rebuild-tmp")
        seen: set[int] = set()
        rows = []
        sources = [j / "base.h5"] if (j / "base.h5").exists() else []
        entries = sorted(p for p in j.glob("trial_*.h5"))
        with h5py.File(tmp, "w", libver=_LIBVER) as out:
            _write_header(
                out,
                config_toml=meta["config_toml"],
                seed=int(meta["seed"]),
                planned=int(meta["planned_trials"]),
                library_version=meta["library_version"],
                created=meta.get("created_utc", self._created),
            )
            trials = out["trials"]
            for src in [*sources, *entries, self.path]:
                if not src.exists():
                    continue
                for rec in _iter_file_trials(src, seen):
                    _write_group(trials, rec)
                    rows.append(_summary_row(rec)[0])
                    seen.add(rec.index)
            if rows:
                _append_summary(out, np.sort(np.array(rows, dtype=_SUMMARY_DTYPE), order="index"))
        _fsync_path(tmp)
        os.replace(tmp, self.path)
        (j / "dirty").unlink(missing_ok=True)
        self._completed = seen
        self.repair_note = (
            f"repaired {self.path} from its journal after an interrupted run: {len(seen)} finished trials kept"
        )

    def _open_for_writing(self) -> None:
        """Start the journal (if needed), mark it dirty, and open or create the main file."""
        if self._h5 is not None:
            return
        j = self._journal
        if self.use_journal and not (j / "meta.json").exists():
            j.mkdir(exist_ok=True)
            has_base = self.path.exists() and bool(self._completed)
            if has_base:  # a consistent copy of what is already there, before it is touched
                shutil.copyfile(self.path, j / "base.h5.tmp")
                _fsync_path(j / "base.h5.tmp")
                os.replace(j / "base.h5.tmp", j / "base.h5")
            meta = {
                "format": JOURNAL_FORMAT,
                "format_version": FORMAT_VERSION,
                "library_version": self._library_version,
                "config_toml": self._config_toml,
                "seed": self.seed,
                "planned_trials": self.planned_trials,
                "created_utc": self._created,
                "base": has_base,
            }
            _atomic_write_text(j / "meta.json", json.dumps(meta, indent=1))
        elif self.use_journal:
            meta = self._read_meta()
            if int(meta["planned_trials"]) != self.planned_trials:
                meta["planned_trials"] = self.planned_trials
                _atomic_write_text(j / "meta.json", json.dumps(meta, indent=1))
        if self.use_journal:
            (j / "dirty").touch()
        if self.path.exists():
            self._h5 = _open_h5(self.path, "r+")
            self._h5.attrs["planned_trials"] = np.int64(self.planned_trials)
        else:
            self._h5 = h5py.File(self.path, "w-", libver=_LIBVER)
            _write_header(
                self._h5,
                config_toml=self._config_toml,
                seed=self.seed,
                planned=self.planned_trials,
                library_version=self._library_version,
                created=self._created,
            )
            self._h5.flush()
        self._file_planned = self.planned_trials

    def _write_journal_entry(self, rec: TrialRecord) -> None:
        final = self._journal / f"trial_{_trial_name(rec.index)}.h5"
        tmp = final.with_name(final.name + ".tmp")
        with h5py.File(tmp, "w", libver=_LIBVER) as f:
            _write_group(f.require_group("trials"), rec, compress=False)
        # No fsync: the journal guards against the writer dying (SIGKILL, OOM, Ctrl-C), whose
        # completed writes the kernel keeps; fsync per trial would only help on power loss.
        os.replace(tmp, final)
