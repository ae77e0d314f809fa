"""The MCAP logger (an observer of the master), and the layout of the files it writes.

File layout (one MCAP file per run, chunks uncompressed with their CRC32 by default, or LZ4
(``compression="lz4"``: 1.7:1 for 8-11 ms more CPU a drive; LZ4 rather than zstd: 25 ms faster for a
35 % larger file, and every MCAP reader decodes both), all indexes and the summary), written by
:class:`golfsim.cosim.mcap_file.BulkWriter` (whole batches of messages per call, the public MCAP
format). A chunk is closed when it holds ``chunk_size`` (512 KiB) bytes, and at the latest
``max_unsaved_s`` (50 ms) of wall-clock time after its first sample (checked at every sample, or at
the end of every block, and written at the next sample of a later instant, so the bound holds up to
one sample's or block's interval),
and at the end of every phase (``sync``): a process killed without warning (SIGKILL) keeps its log
up to what it computed ``max_unsaved_s`` before the kill. In simulated time that is what the run
simulates in 50 ms (docs/performance.md: up to ~0.2 s of the swing, a whole flight); the earlier rule, a chunk every 10 ms of simulated time, cost a chunk per
sample in the flight (50 ms steps) and stays available (``chunk_interval_s``). The readers
(:mod:`golfsim.cosim.mcap_read`) read a truncated or damaged file up to its last complete record and
say so (``RunLog.damaged``, a ``DamagedLogWarning``).

- ``/<component>/signals``: one message per sample of the component, schema
  ``golfsim.<component>.Signals`` (protobuf, generated at run time): ``double time`` then one
  ``double`` per FMU variable, field names sanitized from the FMI names (``head_v[1]`` ->
  ``head_v_1``). The channel metadata maps fields back: ``golfsim.fmi_names`` (JSON list, field
  order after ``time``), ``golfsim.units``, ``golfsim.causalities``.
- ``/<component>/parameters``: one message at the start time, schema ``golfsim.<component>.Parameters``.
- ``/tf``: one ``foxglove.FrameTransforms`` batch per instant, at most one per ``tf_interval_s``
  (1 ms, the Foxglove scene's rate) of simulated time: the frames of every component sampled at that
  instant (parent from the FrameInfo, quaternion from the logged rotation matrix, identity when the
  frame has no rotation variables) and the logger's ``static_frames`` (e.g. a Z-up root above a
  Y-up world, so that a viewer's default camera sees the scene upright), every batch, so a viewer
  that seeks anywhere finds the whole tree. A component's last sample always gets its frames.
- ``/events``: ``golfsim.Event {double time; string name; string data_json}`` (lossless, for the
  readers); the same events, and errors, as ``foxglove.Log`` on ``/log`` for a viewer's log panel
  (the message text starts with the simulation time).
- Channels of the logger's ``writers`` (a generic hook, :class:`ChannelWriter`): e.g. a 3D scene
  (``golfsim.cosim.foxglove_scene``) fed from the same buffered samples.
- ``/errors``: ``golfsim.Error {double time; string kind; string component; string variable;
  string message}``.
- Metadata records ``run``, ``system``, ``parameters``, ``components``, ``versions``,
  ``settings`` (and ``error`` after a failed run); the run's attachments (.ssd, .ssv, ...).

Log time of every message = the run's wall-clock start (``log_time_origin_ns``, ns since the Unix
epoch, UTC; metadata ``run`` and every channel's ``golfsim.log_time_origin_ns``) + the simulation
time in integer ns, ``round(t * 1e9)``; the simulation time itself stays in every message of ours
(the ``time`` field) and the readers give it back (``SignalTable.sim_time_ns``). A logger given
``log_time_origin_ns=0`` writes simulation time from zero (the format before wall-clock times).

Hot path: ``on_sample`` (one sample) and ``on_samples`` (a compiled run's block: a slice copy per
component) copy the values into preallocated buffers; at every ``flush_every`` samples, and at the
end, they are written into pooled arrays of whole MCAP Message records whose data is already the
protobuf wire format (:func:`golfsim.cosim.mcap_file.record_dtype`, :mod:`golfsim.cosim.protoschema`),
and the pending messages of all channels are merged by log time and added to the open chunk as
one batch (``BulkWriter.add_streams``).

Samples that may be superseded (``provisional``): the drive logs the swing past where a strike may
lie before the strike search has chosen the ball; they go to ``/<component>/provisional_signals``,
and once the final samples are in the log (``supersede_provisional``) a metadata record says so.
The logger only observes: it never calls the master or an FMU (a drive with and without a log gives
the same results, tests/drive/test_no_log.py).

The readers live in :mod:`golfsim.cosim.mcap_read` and the shared encodings in
:mod:`golfsim.cosim.mcap_layout`; both are re-exported here (the names the code base imports).
"""
from __future__ import annotations

import functools
import json
import math
import os
import time
from dataclasses import dataclass

import numpy as np

from .interrupts import deferred
from .mcap_file import COMPRESSIONS, BulkWriter, Packed, record_dtype
from .mcap_io import LogFile, LogWriteError, salvage
from .mcap_layout import (
    _FAILED,
    ERRORS_TOPIC,
    EVENTS_TOPIC,
    FORMAT,
    LOG_TOPIC,
    ORIGIN_KEY,
    PROVISIONAL_KIND,
    PROVISIONAL_SUPERSEDED,
    SCHEMA_PACKAGE,
    TF_TOPIC,
    Composer,
    StaticFrame,
    ValueProgram,
    _address,
    _frame_transforms_schema,
    _FrameCodec,
    _len_field,
    _select_c,
    _timestamp_field,
    foxglove_schema,
    log_time_ns,
    parameters_topic,
    rotation_to_quaternion,
    select_reference,
    signals_topic,
    small_varint,
    timestamp_fields,
)
from .mcap_read import (
    DamagedLogWarning,
    FrameTrack,
    McapReadError,
    RunLog,
    SignalTable,
    check_mcap_file,
    read_attachments,
    read_errors,
    read_events,
    read_frames,
    read_log,
    read_metadata,
    read_parameters,
    read_signal_tables,
    read_signals,
)
from .native import log_kernel
from .observer import Event, Observer, RunError, RunInfo
from .protoschema import (
    TYPE_DOUBLE,
    TYPE_STRING,
    DoubleRecordSchema,
    StructSchema,
    message_class,
    sanitize_field_names,
    sanitize_package,
    varint,
)


class McapLogError(Exception):
    """The logger cannot log this run (bad frame description, negative time, ...)."""


class ChannelWriter:
    """A generic hook of :class:`McapLogger`: extra channels computed from the samples it buffers.

    ``start(ctx)`` once (register channels with ``ctx.register_channel``, look up columns with
    ``ctx.columns``); ``encode(k, block, log_ns)`` at every flush for component k's buffered samples
    (``block``: (n, 1 + n_signals) float64, column 0 the simulation time; ``log_ns``: their MCAP log
    times) returns ``[(channel, log_times (int64 array), [message bytes] or a mcap_file.Packed)]``; ``finish()`` at the
    end returns the same (e.g. a last frame). Must not keep references to ``block``."""

    def start(self, ctx: WriterContext) -> None:
        pass

    def encode(self, k: int, block: np.ndarray, log_ns: np.ndarray) -> list:
        return []

    def finish(self) -> list:
        return []


@dataclass
class WriterContext:
    """What a :class:`ChannelWriter` gets at start: the components (names, in index order) and the
    columns of each one's logged signals, the log-time origin, and channel registration."""

    components: list[str]
    signal_names: list[list[str]]        # per component: FMI names of the logged signals, columns 1..
    units: list[list[str]]
    origin_ns: int
    _writer: BulkWriter

    def columns(self, k: int) -> dict[str, int]:
        """FMI name -> column in the blocks handed to ``encode`` (column 0 is the time)."""
        return {n: j + 1 for j, n in enumerate(self.signal_names[k])}

    def register_channel(self, topic: str, schema: tuple[str, bytes], metadata: dict[str, str] | None = None) -> int:
        w = self._writer
        sid = w.register_schema(schema[0], "protobuf", schema[1])
        return w.register_channel(topic, "protobuf", sid, metadata={ORIGIN_KEY: str(self.origin_ns), **(metadata or {})})



# --------------------------------------------------------------------------------------------

_EVENT_FIELDS = [("time", TYPE_DOUBLE), ("name", TYPE_STRING), ("data_json", TYPE_STRING)]
_ERROR_FIELDS = [("time", TYPE_DOUBLE), ("kind", TYPE_STRING), ("component", TYPE_STRING),
                 ("variable", TYPE_STRING), ("message", TYPE_STRING)]

_MEDIA_TYPES = {".ssd": "application/xml", ".ssv": "application/xml", ".ssm": "application/xml",
                ".xml": "application/xml", ".json": "application/json", ".toml": "application/toml",
                ".txt": "text/plain", ".csv": "text/csv"}


def _meta_str(value) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, float):
        return repr(value)
    try:
        return json.dumps(value, default=str)
    except (TypeError, ValueError):
        return str(value)


@functools.lru_cache(maxsize=1)
def _struct_schemas() -> tuple[StructSchema, StructSchema]:
    """The Event and Error schemas (generated protobuf classes), built once per process."""
    return (StructSchema(f"{SCHEMA_PACKAGE}.Event", _EVENT_FIELDS),
            StructSchema(f"{SCHEMA_PACKAGE}.Error", _ERROR_FIELDS))


_SCHEMAS: dict[tuple[str, tuple[str, ...]], DoubleRecordSchema] = {}


def _schema(full_name: str, fields) -> DoubleRecordSchema:
    """The record schema of these fields, built once per process (a session's drives share it; the
    schema is never changed after it is built)."""
    key = (full_name, tuple(fields))
    s = _SCHEMAS.get(key)
    if s is None:
        if len(_SCHEMAS) > 256:
            _SCHEMAS.clear()
            _POOL.clear()
        s = _SCHEMAS[key] = DoubleRecordSchema(full_name, list(fields))
    return s


class _Buffers:
    """A component's sample buffers: the wire format (tags filled in), the float64 rows the samples
    are copied into, and per-row views of them. Built once per (schema, rows) and pooled: a logger
    takes them at its start and gives them back at its close, so a session's drives reuse them."""

    __slots__ = ("key", "records", "buf", "vals", "tcol", "rowv")

    def __init__(self, schema: DoubleRecordSchema, rows: int):
        self.key = (id(schema), rows)
        # whole MCAP Message records (the writer fills their heads); their data is the wire format,
        # filled from vals at every flush
        self.records = np.empty(rows, dtype=record_dtype(np.dtype((schema.field_dtype, (len(schema.field_names),)))))
        self.buf = self.records["data"]                          # (rows, n_fields): tags and values
        self.buf["tag"] = schema.new_buffer(1)["tag"]
        self.vals = np.zeros((rows, len(schema.field_names)))   # (rows, 1 + n_signals): time, signals
        self.tcol = self.vals[:, 0]
        self.rowv = [self.vals[i, 1:] for i in range(rows)]     # contiguous row views: one take per sample


_POOL: dict[tuple[int, int], list[_Buffers]] = {}
_FIELDS: dict[tuple[str, ...], list[str]] = {}


def _take_buffers(schema: DoubleRecordSchema, rows: int) -> _Buffers:
    free = _POOL.get((id(schema), rows))
    return free.pop() if free else _Buffers(schema, rows)


def _give_back(b: _Buffers) -> None:
    free = _POOL.setdefault(b.key, [])
    if len(free) < 4:
        free.append(b)


@dataclass(frozen=True)
class _Layout:
    """What a component's channels are made of, from its variables alone: the signals (every variable
    but the parameters, in index order) and the parameters, their schemas and JSON descriptions."""

    schema: DoubleRecordSchema
    keep: np.ndarray
    names_json: str
    units_json: str
    causalities_json: str
    types_json: str
    signal_index: dict
    param_schema: DoubleRecordSchema | None
    param_idx: np.ndarray | None
    param_names_json: str
    param_units_json: str


_LAYOUTS: dict[tuple[str, int], tuple[tuple, _Layout]] = {}


def _layout(name: str, variables: tuple) -> _Layout:
    """The component's :class:`_Layout`, built once per variable list (the master hands a session's
    drives the same tuple of VariableInfo; it is kept with the entry, so its id is not reused)."""
    key = (name, id(variables))
    got = _LAYOUTS.get(key)
    if got is not None and got[0] is variables:
        return got[1]
    if [v.index for v in variables] != list(range(len(variables))):
        raise McapLogError(f"{name}: variable indices are not 0..n-1 in order")
    pkg = f"{SCHEMA_PACKAGE}.{sanitize_package(name)}"
    # every variable but the parameters at every sample; the parameters once
    sig_vars = [v for v in variables if v.causality != "parameter"]
    par_vars = [v for v in variables if v.causality == "parameter"]
    fmi_names = [v.name for v in sig_vars]
    pnames = [v.name for v in par_vars]
    lay = _Layout(
        schema=_schema(f"{pkg}.Signals", _signal_fields(fmi_names)),
        keep=np.array([v.index for v in sig_vars], dtype=np.intp),
        names_json=_json_list(fmi_names), units_json=_json_list([v.unit for v in sig_vars]),
        causalities_json=_json_list([v.causality for v in sig_vars]), types_json=_json_list([v.type for v in sig_vars]),
        signal_index={n: k for k, n in enumerate(fmi_names)},
        param_schema=_schema(f"{pkg}.Parameters", _param_fields(pnames)) if par_vars else None,
        param_idx=np.array([v.index for v in par_vars], dtype=np.intp) if par_vars else None,
        param_names_json=_json_list(pnames), param_units_json=_json_list([v.unit for v in par_vars]))
    if len(_LAYOUTS) > 256:
        _LAYOUTS.clear()
    if not isinstance(variables, tuple):         # a list can change: not kept
        return lay
    _LAYOUTS[key] = (variables, lay)
    return lay


_JSON_LISTS: dict[tuple, str] = {}


def _json_list(items: list) -> str:
    """``json.dumps(items)`` of a list of strings, computed once per list (a session's drives
    describe the same channels)."""
    key = tuple(items)
    got = _JSON_LISTS.get(key)
    if got is None:
        if len(_JSON_LISTS) > 1024:
            _JSON_LISTS.clear()
        got = _JSON_LISTS[key] = json.dumps(list(key))
    return got


def _signal_fields(fmi_names: list[str]) -> list[str]:
    """Protobuf field names of the signals (``time`` first), computed once per list of names."""
    key = tuple(fmi_names)
    f = _FIELDS.get(key)
    if f is None:
        if len(_FIELDS) > 256:
            _FIELDS.clear()
        f = _FIELDS[key] = ["time"] + sanitize_field_names(fmi_names, reserved=["time"])
    return f


def _param_fields(fmi_names: list[str]) -> list[str]:
    """Protobuf field names of the parameters, computed once per list of names."""
    key = ("parameters",) + tuple(fmi_names)
    f = _FIELDS.get(key)
    if f is None:
        if len(_FIELDS) > 256:
            _FIELDS.clear()
        f = _FIELDS[key] = sanitize_field_names(fmi_names)
    return f


def _as_slice(idx: np.ndarray) -> slice | np.ndarray:
    """``idx`` as the slice it is when its positions are consecutive (a slice copies a block of
    samples ~7x faster than the index array), else ``idx``."""
    if len(idx) and np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
        return slice(int(idx[0]), int(idx[0]) + len(idx))
    return idx


class _ComponentLog:
    __slots__ = ("name", "schema", "channel", "buffers", "records", "buf", "vals", "tcol", "rowv", "rows", "n", "frames", "keep", "param_idx", "param_schema",
                 "param_channel", "params_written", "other_channel", "next_tf_t", "tf_tail")

    def __init__(self, name: str, schema: DoubleRecordSchema, channel: int, rows: int, keep: np.ndarray):
        self.name = name
        self.schema = schema
        self.channel = channel
        b = self.buffers = _take_buffers(schema, rows)
        self.records, self.buf, self.vals, self.tcol, self.rowv = b.records, b.buf, b.vals, b.tcol, b.rowv
        self.rows = rows
        self.n = 0
        # positions of the logged signals in the master's value array: a slice when they are one
        # run (the usual case: every variable but the parameters), copied without fancy indexing
        self.keep = _as_slice(keep)
        self.frames: list[tuple[_FrameCodec, list[int], list[int]]] = []  # codec, pos cols, R cols
        self.param_idx: np.ndarray | None = None   # parameters: logged once, at the component's first sample
        self.param_schema: DoubleRecordSchema | None = None
        self.param_channel = 0
        self.params_written = False
        self.other_channel = 0            # the provisional (strike-zone) channel while the final one is in use
        self.next_tf_t = -math.inf        # simulated time of the component's next /tf entry
        self.tf_tail = None               # (row, log time) of the last sample if it got no /tf entry


class McapLogger(Observer):
    """Writes a run to an MCAP file (see the module docstring for the layout).

    ``flush_every``: samples per component buffered before encoding and writing a batch.
    ``chunk_size``: MCAP chunk size in bytes (uncompressed) at which a chunk is closed (512 KiB:
    small enough that a nearly full disk still takes the first chunks, tests/cli/test_hardening.py row 12).
    ``max_unsaved_s``: wall-clock time (s) after the first sample of the open chunk at which the
    buffered samples are written as a closed chunk and handed to the OS, so a process killed without
    warning (SIGKILL, power aside) loses at most what it computed in this long (the readers recover
    the rest). ``chunk_interval_s`` (default None: off): also close a chunk every this much
    simulated time (a bound in simulated time; in a drive's flight, 50 ms steps, a chunk per sample).
    ``tf_interval_s``: at most one ``/tf`` batch per this much simulated time (and at every
    component's last sample). ``clock``: the wall clock (s) of ``max_unsaved_s``.
    ``log_time_origin_ns``: MCAP log time of simulation time 0 (default: the wall clock at
    ``on_start``, ns since the Unix epoch; 0: log times are simulation times).
    ``static_frames``: :class:`StaticFrame` transforms written into every ``/tf`` batch.
    ``writers``: :class:`ChannelWriter` hooks adding channels computed from the samples.
    ``compression``: the chunks' compression, "" (none, with the chunk's CRC32; the default: a
    drive's log 5.4 MB instead of 3.2 MB, for 7-9 ms less CPU a drive) or "lz4".
    """

    def __init__(self, path: str | os.PathLike, flush_every: int = 512, chunk_size: int = 512 * 1024,
                 chunk_interval_s: float | None = None, *, max_unsaved_s: float = 0.05,
                 tf_interval_s: float = 0.001, log_time_origin_ns: int | None = None,
                 static_frames=(), writers=(), clock=time.perf_counter, compression: str = ""):
        if flush_every < 1:
            raise ValueError("flush_every must be >= 1")
        if chunk_interval_s is not None and not chunk_interval_s > 0:
            raise ValueError("chunk_interval_s must be > 0 (or None)")
        if not max_unsaved_s > 0:
            raise ValueError("max_unsaved_s must be > 0")
        if not tf_interval_s >= 0:
            raise ValueError("tf_interval_s must be >= 0")
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression {compression!r}: one of {', '.join(map(repr, COMPRESSIONS))}")
        self.compression = compression
        self.path = os.fspath(path)
        self.flush_every = int(flush_every)
        self.chunk_size = int(chunk_size)
        self.chunk_interval_s = math.inf if chunk_interval_s is None else float(chunk_interval_s)
        self.max_unsaved_s = float(max_unsaved_s)
        self.tf_interval_s = float(tf_interval_s)
        self._clock = clock
        self._deadline = math.inf         # wall clock at which the open chunk is closed (inf: no sample in it)
        if log_time_origin_ns is not None and log_time_origin_ns < 0:
            raise ValueError("log_time_origin_ns must be >= 0 (MCAP log times are unsigned ns)")
        self.log_time_origin_ns = log_time_origin_ns
        self._origin = 0                  # set at on_start
        self.static_frames = tuple(static_frames)
        self.writers = tuple(writers)
        self._static_tf: list[bytes] = []  # encoded FrameTransform tails of the static frames
        self._log_channel = 0
        self._next_chunk_t = math.inf     # simulated time at which the open chunk is closed
        self._writer: BulkWriter | None = None
        self._file: LogFile | None = None
        self._closed = False
        self._provisional = False
        self._comps: list[_ComponentLog] = []
        self._pending: list[tuple[int, int, bytes]] = []   # (log_time, channel, data): events, errors
        self._tf_channel = 0
        self._tf_composers: dict[tuple[int, ...], Composer] = {}
        self._due_t = math.inf            # the sample time at which a flush or chunk close fell due
        self._due_close = False           # ... a chunk close (else a flush)
        self._events_channel = 0
        self._errors_channel = 0
        self._event_schema, self._error_schema = _struct_schemas()
        self.messages_written = 0

    # ---- observer hooks ------------------------------------------------------------------
    def on_start(self, run: RunInfo) -> None:
        try:
            self._on_start(run)
        except OSError as e:            # the log folder's file system is full, a quota, EIO
            self._io_failed(e, run.start_time)

    def _on_start(self, run: RunInfo) -> None:
        if self._writer is not None:
            raise McapLogError("McapLogger.on_start called twice; use one logger per run")
        if run.start_time < 0:
            raise McapLogError(f"start_time {run.start_time} s < 0: MCAP log times are unsigned ns")
        self._origin = time.time_ns() if self.log_time_origin_ns is None else int(self.log_time_origin_ns)
        self._open()
        w = self._writer
        t0 = self._origin + log_time_ns(run.start_time)
        origin_md = {ORIGIN_KEY: str(self._origin)}
        self._next_chunk_t = run.start_time + self.chunk_interval_s
        self._tf_channel = 0
        if run.frames:
            name, data = _frame_transforms_schema()
            self._tf_channel = w.register_channel(TF_TOPIC, "protobuf", w.register_schema(name, "protobuf", data),
                                                  metadata={"golfsim.kind": "tf", **origin_md})
            self._static_tf = [_FrameCodec(f.parent, f.child).encode(np.array([f.translation], dtype=float),
                                                                     np.array([f.quaternion], dtype=float))
                               for f in self.static_frames]

        for comp in run.components:
            pkg = f"{SCHEMA_PACKAGE}.{sanitize_package(comp.name)}"
            lay = _layout(comp.name, comp.variables)
            schema = lay.schema
            sid = w.register_schema(schema.full_name, "protobuf", schema.schema_data)
            chan = w.register_channel(signals_topic(comp.name), "protobuf", sid, metadata={
                "golfsim.kind": "signals",
                "golfsim.component": comp.name,
                "golfsim.fmi_names": lay.names_json,
                "golfsim.units": lay.units_json,
                "golfsim.causalities": lay.causalities_json,
                "golfsim.types": lay.types_json,
                **origin_md,
            })
            # rows: a full buffer is written at the next later instant, so the same instant's
            # samples (and a repeated time, at an event) still fit
            log = _ComponentLog(comp.name, schema, chan, self.flush_every + 4, lay.keep)
            # samples that may be superseded (the swing past where a strike may lie, before the strike
            # search has chosen the ball): written live here, read only from a log cut short
            log.other_channel = w.register_channel(f"/{comp.name}/{PROVISIONAL_KIND}", "protobuf", sid, metadata={
                "golfsim.kind": PROVISIONAL_KIND, "golfsim.component": comp.name,
                "golfsim.fmi_names": lay.names_json})
            self._comps.append(log)
            if lay.param_schema is not None:
                pschema = lay.param_schema
                psid = w.register_schema(pschema.full_name, "protobuf", pschema.schema_data)
                log.param_channel = w.register_channel(parameters_topic(comp.name), "protobuf", psid, metadata={
                    "golfsim.kind": "parameters", "golfsim.component": comp.name,
                    "golfsim.fmi_names": lay.param_names_json, "golfsim.units": lay.param_units_json,
                    **origin_md})
                log.param_schema = pschema
                log.param_idx = lay.param_idx
            elif comp.parameters:   # parameters given only as values (no parameter variables): at the start
                numeric = {}
                for k, v in comp.parameters.items():
                    try:
                        numeric[k] = float(v)
                    except (TypeError, ValueError):
                        pass
                if numeric:
                    pnames = list(numeric)
                    pschema = _schema(f"{pkg}.Parameters", _param_fields(pnames))
                    psid = w.register_schema(pschema.full_name, "protobuf", pschema.schema_data)
                    pchan = w.register_channel(parameters_topic(comp.name), "protobuf", psid, metadata={
                        "golfsim.kind": "parameters", "golfsim.component": comp.name,
                        "golfsim.fmi_names": _json_list(pnames), **origin_md})
                    self._pending.append((t0, pchan, pschema.encode(np.array([numeric[p] for p in pnames]))))

        by_name = {c.name: i for i, c in enumerate(run.components)}
        for fr in run.frames:
            if fr.component not in by_name:
                raise McapLogError(f"frame {fr.name!r}: no component {fr.component!r} in the run")
            comp = run.components[by_name[fr.component]]
            index = _layout(comp.name, comp.variables).signal_index
            missing = [n for n in (*fr.position, *fr.rotation) if n not in index]
            if missing or len(fr.position) != 3 or len(fr.rotation) not in (0, 9):
                raise McapLogError(f"frame {fr.name!r}: needs 3 position and 9 (or no: identity) rotation "
                                   f"variables of {fr.component!r}; missing {missing}")
            self._comps[by_name[fr.component]].frames.append((
                _FrameCodec(fr.parent, fr.name),
                [1 + index[n] for n in fr.position],       # +1: column 0 is time
                [1 + index[n] for n in fr.rotation] or None))

        if self.writers:
            ctx = WriterContext(
                components=[c.name for c in run.components],
                signal_names=[[v.name for v in c.variables if v.causality != "parameter"] for c in run.components],
                units=[[v.unit for v in c.variables if v.causality != "parameter"] for c in run.components],
                origin_ns=self._origin, _writer=w)
            for wr in self.writers:
                wr.start(ctx)

        self._event_schema_register()
        self._write_metadata(run)
        for name, data in run.attachments.items():
            ext = os.path.splitext(name)[1].lower()
            if isinstance(data, str):
                data = data.encode()
            w.add_attachment(create_time=0, log_time=t0, name=name,
                             media_type=_MEDIA_TYPES.get(ext, "application/octet-stream"), data=bytes(data))
        w.flush()        # header, metadata and attachments reach the OS before the first sample

    def on_sample(self, t: float, k: int, values: np.ndarray) -> None:
        if self._closed:
            return
        if t > self._due_t:
            # a flush (a buffer is full) or a chunk close (max_unsaved_s, chunk_interval_s) fell due at
            # an earlier sample: every component's samples of that instant are in now, so that instant's
            # /tf batch is whole; write them before this later sample
            self._write_due()
        c = self._comps[k]
        if not c.params_written:
            self._write_parameters(c, t, values)
        n = c.n
        if n == c.rows:                       # samples out of time order filled a buffer (not expected)
            self._write_due(close=False)
            n = 0
        c.tcol[n] = t
        c.rowv[n][:] = values[c.keep]
        c.n = n + 1
        now = self._clock()
        if self._deadline == math.inf:        # the open chunk's first unsaved sample
            self._deadline = now + self.max_unsaved_s
        if now >= self._deadline or t >= self._next_chunk_t:
            self._due_close = True
            if t < self._due_t:
                self._due_t = t
        elif n + 1 >= self.flush_every and t < self._due_t:
            self._due_t = t

    def on_samples(self, times: np.ndarray, blocks) -> None:
        """A block of samples (``Observer.on_samples``: every component's at each instant), copied
        into the buffers a slice at a time, with on_sample's rules: a flush or chunk close that fell
        due is written before a later instant; a buffer is due at ``flush_every`` rows, a chunk at
        its ``chunk_interval_s`` instant (split there) and at its wall-clock deadline (checked at the
        end of each block: the bound holds up to one block's computation)."""
        if self._closed:
            return
        m = len(times)
        comps = [(self._comps[k], b) for k, b in blocks]
        if not comps:
            return
        i = 0
        while i < m:
            if times[i] > self._due_t:
                self._write_due()
            room = self.flush_every - max(c.n for c, _ in comps)
            if room <= 0:                     # the same instant filled a buffer (not expected)
                self._write_due(close=False)
                continue
            j = min(m, i + room)
            if self._next_chunk_t <= times[j - 1]:   # the simulated-time chunk rule: due at that sample
                j = i + 1 + int(np.searchsorted(times[i:j], self._next_chunk_t, side="left"))
                j = min(j, m)
            for c, b in comps:
                if not c.params_written:
                    self._write_parameters(c, float(times[i]), b[i])
                n0, n1 = c.n, c.n + (j - i)
                c.tcol[n0:n1] = times[i:j]
                c.vals[n0:n1, 1:] = b[i:j, c.keep]
                c.n = n1
            t = float(times[j - 1])
            now = self._clock()
            if self._deadline == math.inf:
                self._deadline = now + self.max_unsaved_s
            if now >= self._deadline or t >= self._next_chunk_t:
                self._due_close = True
                if t < self._due_t:
                    self._due_t = t
            elif max(c.n for c, _ in comps) + 1 >= self.flush_every and t < self._due_t:
                self._due_t = t
            i = j

    def _write_due(self, close: bool | None = None) -> None:
        """The flush or chunk close that fell due (``close``: force the one or the other)."""
        t = self._due_t if math.isfinite(self._due_t) else self._last_time()
        close = self._due_close if close is None else close
        try:
            if close:
                self._close_chunk(t)
            else:
                self._flush()
        except OSError as e:
            self._io_failed(e, t)

    def _io_failed(self, e: OSError, t: float) -> None:
        """Writing failed: the file is cut back to its last complete chunk and closed with an error
        record where there is room (cosim.mcap_io.salvage); LogWriteError stops the run."""
        message = f"the log cannot be written: {e.strerror or e}"
        ok = self._salvage(RunError(time=t, message=message, kind="error"))
        raise LogWriteError(self.path, e, t, ok) from None

    def _salvage(self, error: RunError) -> bool:
        self._closed = True
        t = error.time if math.isfinite(error.time) and error.time >= 0 else 0.0
        data = self._error_schema.encode(time=float(error.time), kind=error.kind, component=error.component,
                                         variable=error.variable, message=error.message)
        return salvage(self._file, self._errors_channel, data, log_time_ns(t), {
            "time": repr(float(error.time)), "kind": error.kind, "component": error.component,
            "variable": error.variable, "message": error.message})

    @property
    def is_provisional(self) -> bool:
        """Whether samples go to the provisional channels now (:meth:`provisional`)."""
        return self._provisional

    def provisional(self, on: bool) -> None:
        """From now on, write samples to the provisional channels (``on``) or back to the final ones.
        Provisional samples reach the file as live ones do (the same chunk rule), so a killed run
        keeps them; a finished log holds the final samples (replayed by the caller) on the
        signals channels, and readers use the provisional ones only when the file was cut short."""
        if on == self._provisional:
            return
        if not self._closed and self._writer is not None:
            try:
                self._flush()                 # what is buffered belongs to the channels in use so far
            except OSError as e:
                self._io_failed(e, self._last_time())
        for c in self._comps:
            c.channel, c.other_channel = c.other_channel, c.channel
        self._provisional = on
        if not on:
            self._next_chunk_t = -math.inf    # the caller replays earlier samples next: chunks by their time

    def supersede_provisional(self) -> None:
        """The final samples of the provisional span are in the log now (replayed by the caller):
        close the chunk and say so in the file (metadata ``provisional_superseded``), after which a
        reader of a log cut short no longer uses the provisional samples."""
        self.sync(lambda: self._writer.add_metadata(PROVISIONAL_SUPERSEDED, {"time": repr(self._last_time())}))

    def sync(self, then=None) -> None:
        """Close the open chunk now (at the end of a phase): what was simulated is in the file; then
        ``then()`` (a record that must follow it), under the same I/O error handling."""
        if self._closed or self._writer is None:
            return
        try:
            with deferred():
                self._flush()
                self._writer.flush()
                self._deadline = math.inf
                if then is not None:
                    then()
        except OSError as e:
            self._io_failed(e, self._last_time())

    def _close_chunk(self, t: float) -> None:
        """Write every buffered sample, close the chunk and hand the bytes to the OS (``t``: the
        simulated time from which the next chunk_interval_s counts)."""
        self._next_chunk_t = t + self.chunk_interval_s
        if self._closed or self._writer is None:
            return
        with deferred():
            self._flush()
            self._writer.flush()
            self._deadline = math.inf

    def _write_parameters(self, c: _ComponentLog, t: float, values: np.ndarray) -> None:
        """A component's parameters, once, with the values in force at its first sample (for a
        component initialised mid-run, e.g. the ball flight at impact, its launch parameters)."""
        c.params_written = True
        if c.param_schema is None or self._writer is None or self._closed:
            return
        lt = self._origin + log_time_ns(max(t, 0.0))
        self._pending.append((lt, c.param_channel, c.param_schema.encode(values[c.param_idx])))

    def on_event(self, event: Event) -> None:
        if self._closed or self._writer is None:
            return
        data_json = json.dumps(event.data, default=_json_default)
        data = self._event_schema.encode(time=float(event.time), name=event.name, data_json=data_json)
        lt = self._origin + log_time_ns(max(event.time, 0.0))
        self._pending.append((lt, self._events_channel, data))
        self._pending.append((lt, self._log_channel, self._foxglove_log(
            lt, 2, f"t = {event.time:.9f} s: {event.name} {data_json}")))     # 2: foxglove.Log.INFO

    def _foxglove_log(self, lt: int, level: int, text: str) -> bytes:
        """A foxglove.Log message (1 timestamp, 2 level, 3 message, 4 name)."""
        return (_timestamp_field(lt) + b"\x10" + varint(level) + _len_field(3, text.encode())
                + _len_field(4, b"golfsim"))

    def on_finish(self) -> None:
        self.close()

    def on_error(self, error: RunError) -> None:
        if self._closed:
            return
        if self._writer is None:          # failed before on_start: still leave a readable file
            self._origin = time.time_ns() if self.log_time_origin_ns is None else int(self.log_time_origin_ns)
            self._open()
            self._event_schema_register()
        t = error.time if math.isfinite(error.time) and error.time >= 0 else 0.0
        data = self._error_schema.encode(time=float(error.time), kind=error.kind, component=error.component,
                                         variable=error.variable, message=error.message)
        lt = self._origin + log_time_ns(t)
        self._pending.append((lt, self._errors_channel, data))
        where = f" [{error.component}{' ' + error.variable if error.variable else ''}]" if error.component else ""
        self._pending.append((lt, self._log_channel, self._foxglove_log(
            lt, 4, f"t = {error.time:.9f} s: {error.kind}: {error.message}{where}")))   # 4: foxglove.Log.ERROR
        try:
            with deferred():
                self._flush()
                self._writer.add_metadata("error", {
                    "time": repr(float(error.time)), "kind": error.kind, "component": error.component,
                    "variable": error.variable, "message": error.message})
        except OSError:                   # no room for the rest: the last complete chunk and this error
            self._salvage(error)
        finally:
            try:
                self.close()
            except LogWriteError:
                pass                      # the run's own error is the one reported

    # ---- lifecycle -------------------------------------------------------------------------
    def close(self) -> None:
        """Write pending messages, the summary and the indexes; close the file. Idempotent."""
        if self._closed or self._writer is None:
            self._closed = True
            return
        with deferred():
            try:
                try:
                    self._flush(final=True)
                finally:
                    self._closed = True
                    self._writer.finish()
            except OSError as e:
                t = self._last_time()
                ok = self._salvage(RunError(time=t, message=f"the log cannot be finished: {e.strerror or e}",
                                            kind="error"))
                raise LogWriteError(self.path, e, t, ok) from None
            self._file.close()
            for c in self._comps:             # the buffers are free for the next logger (a session's next drive)
                c.n = 0
                _give_back(c.buffers)

    def __enter__(self) -> McapLogger:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc is not None and not self._closed:
            kind = "interrupted" if isinstance(exc, KeyboardInterrupt) else "error"
            self.on_error(RunError(time=self._last_time(), message=f"{exc_type.__name__}: {exc}", kind=kind))
        self.close()

    # ---- internals -------------------------------------------------------------------------
    def _open(self) -> None:
        self._file = LogFile(self.path)       # unbuffered; knows the end of the last complete chunk
        self._writer = BulkWriter(self._file, chunk_size=self.chunk_size, compression=self.compression)
        self._writer.start(profile="", library=f"golfsim golfsim.cosim.mcap_log ({FORMAT})")

    def _event_schema_register(self) -> None:
        w = self._writer
        sid = w.register_schema(self._event_schema.full_name, "protobuf", self._event_schema.schema_data)
        self._events_channel = w.register_channel(EVENTS_TOPIC, "protobuf", sid, metadata={"golfsim.kind": "events"})
        sid = w.register_schema(self._error_schema.full_name, "protobuf", self._error_schema.schema_data)
        self._errors_channel = w.register_channel(ERRORS_TOPIC, "protobuf", sid, metadata={"golfsim.kind": "errors"})
        from foxglove_schemas_protobuf.Log_pb2 import Log
        name, data = foxglove_schema(Log)
        self._log_channel = w.register_channel(LOG_TOPIC, "protobuf", w.register_schema(name, "protobuf", data),
                                               metadata={ORIGIN_KEY: str(self._origin)})

    def _write_metadata(self, run: RunInfo) -> None:
        w = self._writer
        w.add_metadata("run", {"title": run.title, "start_time": repr(float(run.start_time)), "format": FORMAT,
                               "log_time_origin_ns": str(self._origin),
                               "log_time": "log_time_origin_ns + round(simulation time s * 1e9)"})
        w.add_metadata("system", {"description": run.system_description})
        w.add_metadata("parameters", {f"{c.name}/{k}": _meta_str(v) for c in run.components
                                      for k, v in c.parameters.items()})
        comps = {}
        for c in run.components:
            comps.update({f"{c.name}/guid": c.guid, f"{c.name}/sha256": c.sha256,
                          f"{c.name}/fmu_path": c.fmu_path, f"{c.name}/model_identifier": c.model_identifier})
        w.add_metadata("components", comps)
        w.add_metadata("versions", {k: _meta_str(v) for k, v in run.package_versions.items()})
        w.add_metadata("settings", {k: _meta_str(v) for k, v in run.settings.items()})

    def _last_time(self) -> float:
        times = [c.vals[c.n - 1, 0] for c in self._comps if c.n]
        return float(max(times)) if times else 0.0

    def _flush(self, final: bool = False) -> None:
        """Encode the buffered samples of every component (their frames, the writers' channels),
        merge them with the pending events by log time, and add them to the open chunk as one batch."""
        if self._closed or self._writer is None:
            for c in self._comps:
                c.n = 0
            self._pending.clear()
            return
        self._due_t, self._due_close = math.inf, False
        with deferred():
            streams = []      # (channel, log_times, blobs or (data, size)): BulkWriter.add_streams
            origin = self._origin
            tf = []           # (log_times, component, its frames' values at the selected samples)
            for k, c in enumerate(self._comps):
                n = c.n
                if n == 0:
                    continue
                times = c.vals[:n, 0]
                # log time = round(t * 1e9) (rint: half to even, like round); a negative time
                # (never expected: on_start rejects start_time < 0) is clamped to 0 rather than
                # failing the run; the message's own time field keeps the true value
                lt = np.maximum(np.rint(times * 1e9), 0).astype(np.int64) + origin
                c.buf["val"][:n] = c.vals[:n]
                streams.append((c.channel, lt, c.records[:n]))      # records of the wire format
                if not self._provisional:           # frames and scenes: from the final samples only
                    if c.frames:
                        sel = self._tf_rows(c, times)
                        if len(sel):
                            tf.append((lt[sel], k, self._tf_values(c, c.vals[sel])))
                        # the last sample without frames so far: they are written at the end
                        c.tf_tail = None if len(sel) and sel[-1] == n - 1 else (c.vals[n - 1].copy(), int(lt[-1]))
                    for wr in self.writers:
                        streams += wr.encode(k, c.vals[:n], lt)
                c.n = 0
            if final:
                for k, c in enumerate(self._comps):
                    if c.tf_tail is not None:
                        row, lt_last = c.tf_tail
                        c.tf_tail = None
                        tf.append((np.array([lt_last], dtype=np.int64), k, self._tf_values(c, row[None, :])))
            if tf:
                streams.append(self._tf_stream(tf))
            if final:
                for wr in self.writers:
                    streams += wr.finish()
            if self._pending:
                self._pending.sort(key=lambda p: p[0])
                for lt_i, chan, data in self._pending:
                    streams.append((chan, np.array([lt_i], dtype=np.int64), [data]))
                self._pending = []
            if not streams:
                return
            self.messages_written += self._writer.add_streams(streams)

    def _tf_rows(self, c: _ComponentLog, times: np.ndarray) -> np.ndarray:
        """Rows of the buffered samples that get /tf entries: the first at or after the component's
        next /tf instant, then one per tf_interval_s (:func:`~golfsim.cosim.mcap_layout.select`;
        eps = 1e-9 s, the log time's resolution: 0.0009 + 0.001 is not after 0.0019)."""
        lk = log_kernel()
        sel, c.next_tf_t = (select_reference(times, c.next_tf_t, self.tf_interval_s, 1e-9) if lk is None
                            else _select_c(lk, times, c.next_tf_t, self.tf_interval_s, 1e-9))
        return sel

    def _tf_values(self, c: _ComponentLog, vals: np.ndarray) -> np.ndarray:
        """The component's frames at sample rows ``vals``: (rows, 7 per frame: translation x, y, z,
        quaternion x, y, z, w; identity without rotation), by the frames' compiled
        :class:`ValueProgram` or :meth:`_tf_values_reference` (the same doubles)."""
        lk = log_kernel()
        if lk is None:
            return self._tf_values_reference(c, vals)
        frames = c.frames
        got = _TF_BY_FRAMES.get(id(frames))      # (the frames list kept: its id is not reused meanwhile)
        if got is None or got[0] is not frames or len(got[0]) != got[2]:
            key = tuple((tuple(pos), None if rot is None else tuple(rot)) for _, pos, rot in frames)
            prog = _TF_PROGRAMS.get(key)
            if prog is None:
                if len(_TF_PROGRAMS) > 64:
                    _TF_PROGRAMS.clear()
                prog = _TF_PROGRAMS[key] = ValueProgram()
                for pos, rot in key:
                    prog.copy(pos)
                    if rot is None:
                        prog.const((0.0, 0.0, 0.0, 1.0))
                    else:
                        prog.quaternion(rot)
            if len(_TF_BY_FRAMES) > 64:
                _TF_BY_FRAMES.clear()
            got = _TF_BY_FRAMES[id(frames)] = (frames, prog, len(frames))
        return got[1].run(vals, lk=lk)

    def _tf_values_reference(self, c: _ComponentLog, vals: np.ndarray) -> np.ndarray:
        """:meth:`_tf_values` in numpy: every frame's quaternion in one call."""
        m = len(vals)
        out = np.empty((m, 7 * len(c.frames)))
        rot = [f[2] for f in c.frames if f[2] is not None]
        # every frame's quaternions in one call: (frames, m, 4)
        qs = iter(rotation_to_quaternion(vals[:, np.concatenate(rot)].reshape(m, len(rot), 3, 3)
                                         .transpose(1, 0, 2, 3)).reshape(len(rot), m, 4)) if rot else iter(())
        for f, (_, pos_cols, rot_cols) in enumerate(c.frames):
            out[:, 7 * f:7 * f + 3] = vals[:, pos_cols]
            if rot_cols is None:
                out[:, 7 * f + 3:7 * f + 6] = 0.0
                out[:, 7 * f + 6] = 1.0
            else:
                out[:, 7 * f + 3:7 * f + 7] = next(qs)
        return out

    def _tf_composer(self, ks: tuple[int, ...]) -> Composer:
        """FrameTransforms of the frames of components ``ks`` (in order) and the static frames: per
        frame a FrameTransform (field 1) = the instant's timestamp and the frame's tail (built once
        per process for the same frames: ``_TF_COMPOSERS``)."""
        got = self._tf_composers.get(ks)
        if got is None:
            codecs = [f[0] for k in ks for f in self._comps[k].frames]
            templates = [cd.template for cd in codecs] + list(self._static_tf)
            positions = [cd.positions for cd in codecs] + [[] for _ in self._static_tf]
            key = (tuple(templates), tuple(map(tuple, positions)))
            got = _TF_COMPOSERS.get(key)
            if got is None:
                if len(_TF_COMPOSERS) > 64:
                    _TF_COMPOSERS.clear()
                got = _TF_COMPOSERS[key] = Composer(0x0a, templates, positions)
            self._tf_composers[ks] = got
        return got

    def _tf_stream(self, tf: list) -> tuple[int, np.ndarray, list[bytes] | Packed]:
        """One FrameTransforms per instant: the frames of every component at that log time, then the
        static frames, each a FrameTransform (field 1) with the instant's timestamp. Compiled
        (``lk_tf_merge``: the entries' instants merged, any instants); without the helpers, when every
        component has the same instants (the usual case), composed at once (:class:`Composer`),
        otherwise :meth:`_tf_stream_reference` (by instant from each frame's tail)."""
        lk = log_kernel()
        if lk is not None and len(tf) <= 64:
            got = self._tf_stream_c(lk, tf)
            if got is not None:
                return got
        lts0 = tf[0][0]
        if all(len(x[0]) == len(lts0) and np.array_equal(x[0], lts0) for x in tf[1:]) and (
                len(lts0) < 2 or bool(np.all(np.diff(lts0) > 0))):
            comp = self._tf_composer(tuple(x[1] for x in tf))
            vals = np.hstack([x[2] for x in tf]) if len(tf) > 1 else tf[0][2]
            return self._tf_channel, lts0.astype(np.int64), comp.compose_stamped(lts0, vals)
        return self._tf_stream_reference(tf)

    def _tf_stream_c(self, lk, tf: list) -> tuple[int, np.ndarray, Packed] | None:
        """:meth:`_tf_stream` by ``lk_tf_merge`` (None where an entry's instants do not increase: the
        caller's reference then)."""
        ks = tuple([x[1] for x in tf])
        lay = self._tf_composers.get(("merge", *ks))       # (the composers' dict: keys of ints there)
        if lay is None:
            comp = self._tf_composer(ks)
            n_frames = [len(self._comps[k].frames) for k in ks]
            item0 = np.array([sum(n_frames[:i]) for i in range(len(ks))] + n_frames, dtype=np.int64)
            per_msg = len(comp.sizes) * 25 + int(comp.tpl_off[-1])
            lay = self._tf_composers[("merge", *ks)] = (comp, item0, item0.ctypes.data,
                                                        item0.ctypes.data + 8 * len(ks), [7 * f for f in n_frames],
                                                        sum(n_frames), per_msg)
        comp, _, item0_addr, n_items_addr, widths, static0, per_msg = lay
        keep, addr = [], []                 # the entries' arrays (kept alive), their addresses and counts
        for (lt, _, v), w in zip(tf, widths):
            lt = np.ascontiguousarray(lt, dtype=np.int64)
            v = np.ascontiguousarray(v, dtype=np.float64)
            if v.shape != (len(lt), w):
                raise ValueError(f"/tf: {v.shape} values for {len(lt)} instants of {w // 7} frames")
            keep += (lt, v)
            addr += (_address(lt), _address(v), len(lt))
        ent = np.array(addr, dtype=np.uint64).reshape(-1, 3).T.copy()      # rows: instants, values, counts
        total_m = int(ent[2].sum())
        cap = total_m * per_msg
        out = np.empty(max(cap, 1), dtype=np.uint8)
        res = np.empty(2 * total_m + 2, dtype=np.int64)                     # starts (and the end), log times
        tpl, tpl_off, dpos, val_off = comp._addr
        e_addr = _address(ent)
        r_addr = _address(res)
        count = lk.tf_merge(len(tf), e_addr, e_addr + 16 * len(tf), e_addr + 8 * len(tf), item0_addr, n_items_addr,
                            static0, len(self._static_tf), 0x0a, tpl, tpl_off, dpos, val_off, _address(out), cap,
                            r_addr, r_addr + 8 * (total_m + 1), total_m)
        del keep
        if count == _FAILED - 1:
            return None
        if count == _FAILED:
            raise AssertionError("/tf: the batch did not fit its buffer")
        off = res[:count + 1]
        return (self._tf_channel, res[total_m + 1:total_m + 1 + count],
                Packed(out[:int(off[-1])], off[:-1], np.diff(off)))

    def _tf_stream_reference(self, tf: list) -> tuple[int, np.ndarray, list[bytes]]:
        """:meth:`_tf_stream` by instant, each message joined from its frames' tails (any instants)."""
        by_time: dict[int, list[bytes]] = {}
        for lts, k, v in tf:
            frames = self._comps[k].frames
            tails = [codec.encode(v[:, 7 * f:7 * f + 3], v[:, 7 * f + 3:7 * f + 7]) for f, (codec, _, _) in enumerate(frames)]
            sizes = [codec.dtype.itemsize for codec, _, _ in frames]
            for r, t_ns in enumerate(lts.tolist()):
                by_time.setdefault(t_ns, []).extend(t[r * n:(r + 1) * n] for t, n in zip(tails, sizes))
        times = sorted(by_time)
        out = []
        sv, static = small_varint, self._static_tf
        for t_ns, ts in zip(times, timestamp_fields(times)):
            parts = []
            lts_ = len(ts)
            for tail in by_time[t_ns]:
                parts += (b"\x0a", sv(lts_ + len(tail)), ts, tail)
            for tail in static:
                parts += (b"\x0a", sv(lts_ + len(tail)), ts, tail)
            out.append(b"".join(parts))
        return self._tf_channel, np.array(times, dtype=np.int64), out


#: /tf's value programs by the frames' columns, and its composers by the frames' templates: built
#: once per process (a session's drives share them)
_TF_PROGRAMS: dict[tuple, ValueProgram] = {}
_TF_BY_FRAMES: dict[int, tuple[list, ValueProgram, int]] = {}     # id(a component's frames) -> program
_TF_COMPOSERS: dict[tuple, Composer] = {}


def _json_default(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return str(obj)


__all__ = [
    "McapLogger", "McapLogError", "McapReadError", "DamagedLogWarning", "check_mcap_file", "FrameTrack", "SignalTable",
    "RunLog", "read_log", "read_signal_tables", "read_signals", "read_parameters", "read_events",
    "read_errors", "read_frames", "read_metadata", "read_attachments", "rotation_to_quaternion",
    "signals_topic", "parameters_topic", "log_time_ns", "TF_TOPIC", "EVENTS_TOPIC", "ERRORS_TOPIC", "LOG_TOPIC",
    "StaticFrame", "ChannelWriter", "WriterContext", "foxglove_schema", "small_varint", "timestamp_fields",
    "message_class", "PROVISIONAL_KIND", "PROVISIONAL_SUPERSEDED", "ORIGIN_KEY",
]
