"""The MCAP log's layout (topics, metadata keys, log times) and the hand-encoded protobuf pieces the
logger and the Foxglove scene writer share: varints and timestamps from tables, a FrameTransform as a
fixed numpy record, rotation matrices as quaternions. The layout itself is described in
:mod:`golfsim.cosim.mcap_log`; the readers are :mod:`golfsim.cosim.mcap_read`."""
from __future__ import annotations

import ctypes
import functools
from dataclasses import dataclass

import numpy as np

from .native import log_kernel
from .protoschema import varint

FORMAT = "golfsim-mcap/1"
TF_TOPIC = "/tf"
EVENTS_TOPIC = "/events"
LOG_TOPIC = "/log"
ORIGIN_KEY = "golfsim.log_time_origin_ns"
ERRORS_TOPIC = "/errors"
PROVISIONAL_KIND = "provisional_signals"   # McapLogger.provisional: samples that may be superseded
PROVISIONAL_SUPERSEDED = "provisional_superseded"      # metadata: ... and from here they are
SCHEMA_PACKAGE = "golfsim"


def signals_topic(component: str) -> str:
    return f"/{component}/signals"


def parameters_topic(component: str) -> str:
    return f"/{component}/parameters"


def log_time_ns(t: float) -> int:
    """Simulation time t (s) in integer ns, t0 = 0 (the MCAP log time is this + the run's origin)."""
    return round(t * 1e9)


# --------------------------------------------------------------------------------------------
# FrameTransform, hand-encoded (foxglove.FrameTransform, fields: 1 timestamp, 2 parent_frame_id,
# 3 child_frame_id, 4 translation {1 x, 2 y, 3 z}, 5 rotation {1 x, 2 y, 3 z, 4 w}).

@functools.lru_cache(maxsize=64)
def foxglove_schema(cls) -> tuple[str, bytes]:
    """(full name, MCAP protobuf schema data) of an official foxglove_schemas_protobuf message class."""
    from mcap_protobuf.schema import build_file_descriptor_set

    return cls.DESCRIPTOR.full_name, build_file_descriptor_set(cls).SerializeToString()


def _frame_transforms_schema() -> tuple[str, bytes]:
    from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms

    return foxglove_schema(FrameTransforms)


@dataclass(frozen=True)
class StaticFrame:
    """A fixed transform the logger writes into every ``/tf`` batch: ``child`` in ``parent``
    (translation m, rotation quaternion x, y, z, w: parent <- child)."""

    parent: str
    child: str
    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quaternion: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)


def _len_field(number: int, payload: bytes) -> bytes:
    return varint(number << 3 | 2) + varint(len(payload)) + payload


def _timestamp_field(ns: int, tag: bytes = b"\x0a") -> bytes:
    """Field 1 (google.protobuf.Timestamp) of a FrameTransform for ns >= 0 (another field: ``tag``)."""
    sec, nanos = divmod(ns, 1_000_000_000)
    body = (b"\x08" + varint(sec) if sec else b"") + (b"\x10" + varint(nanos) if nanos else b"")
    return tag + varint(len(body)) + body


_SMALL_VARINTS = [varint(i) for i in range(1 << 14)]     # varints of lengths, looked up


def small_varint(n: int) -> bytes:
    """varint(n), from a table for n < 16384 (message lengths)."""
    return _SMALL_VARINTS[n] if n < 16384 else varint(n)


_LOW14 = [bytes((i & 0x7F | 0x80, i >> 7 | 0x80)) for i in range(1 << 14)]   # 14 bits, continued


def _varint_u42(n: int) -> bytes:
    """varint(n) for 0 <= n < 2**42 from tables (nanoseconds, seconds since the epoch)."""
    if n < 16384:
        return _SMALL_VARINTS[n]
    if n < 1 << 28:
        return _LOW14[n & 0x3FFF] + _SMALL_VARINTS[n >> 14]
    return _LOW14[n & 0x3FFF] + _LOW14[n >> 14 & 0x3FFF] + _SMALL_VARINTS[n >> 28]


def timestamp_fields(lt, tag: bytes = b"\x0a") -> list[bytes]:
    """``_timestamp_field`` of every log time (ns, int64 array or list), the same bytes, faster
    (table lookups; the seconds' bytes are reused while they do not change)."""
    out = []
    last_sec, sec_b = -1, b""
    small, v42 = _SMALL_VARINTS, _varint_u42
    for ns in (lt.tolist() if hasattr(lt, "tolist") else lt):
        sec, nanos = divmod(ns, 1_000_000_000)
        if sec != last_sec:
            last_sec = sec
            sec_b = (b"\x08" + (v42(sec) if sec < 1 << 42 else varint(sec))) if sec else b""
        body = sec_b + b"\x10" + v42(nanos) if nanos else sec_b
        out.append(tag + small[len(body)] + body)
    return out


_SIM_TIME_KEY = b"\x0a\x0asim_time_s\x12"
REPR_TIMES = _REPR = object()    # Composer.compose_rows: sim_time_s = repr of each row's time
_FAILED = (1 << 64) - 1          # a compiled helper's "does not fit"


def sim_time_field(text: str) -> bytes:
    """SceneEntity field 6 (KeyValuePair key 1, value 2): sim_time_s = ``text`` (< 64 bytes)."""
    v = text.encode()
    return b"\x32" + bytes((len(v) + 14,)) + _SIM_TIME_KEY + bytes((len(v),)) + v


def _rows_view(block: np.ndarray) -> tuple[np.ndarray, int]:
    """(block as float64 rows whose columns are adjacent, the row stride in doubles): the block itself
    where it already is one (the logger's buffers), else a contiguous copy."""
    if block.dtype != np.float64 or block.ndim != 2 or block.strides[1] != 8 or block.strides[0] % 8:
        block = np.ascontiguousarray(block, dtype=np.float64)
    return block, block.strides[0] // 8 if len(block) > 1 else block.shape[1]


def _address(a: np.ndarray) -> int:
    """The address of a numpy array's first element (a writable contiguous one by ctypes' buffer
    view: 3x faster than ``a.ctypes.data``, which serves the others)."""
    try:
        return ctypes.addressof(ctypes.c_char.from_buffer(a))
    except (TypeError, ValueError, BufferError):
        return a.ctypes.data


def select(t: np.ndarray, nxt: float, interval_s: float, eps: float = 0.0) -> tuple[np.ndarray, float]:
    """(rows of the times ``t``, in order, at or after the next instant, the instant after them): row i
    is selected where ``t[i] >= nxt - eps``, and then the next instant is ``t[i] + interval_s`` (the
    Foxglove scene's rate, eps = 0; ``/tf``'s, eps = 1e-9). Compiled (``lk_select``) or
    :func:`select_reference` (the same rows and instant)."""
    lk = log_kernel()
    if lk is None:
        return select_reference(t, nxt, interval_s, eps)
    return _select_c(lk, t, nxt, interval_s, eps)


def _select_c(lk, t: np.ndarray, nxt: float, interval_s: float, eps: float) -> tuple[np.ndarray, float]:
    if t.dtype != np.float64 or t.ndim != 1 or t.strides[0] % 8:
        t = np.ascontiguousarray(t, dtype=np.float64)
    n = len(t)
    out = np.empty(n, dtype=np.int64)
    if n == 0:
        return out, nxt
    nx = ctypes.c_double(nxt)
    m = lk.select(t.ctypes.data, n, t.strides[0] // 8, ctypes.byref(nx), interval_s, eps, _address(out))
    return out[:m], nx.value


def select_reference(t: np.ndarray, nxt: float, interval_s: float, eps: float = 0.0) -> tuple[np.ndarray, float]:
    """:func:`select` in Python: the first sample at or after the next instant, in time order."""
    sel = []
    for i, ti in enumerate(t.tolist()):
        if ti >= nxt - eps:
            sel.append(i)
            nxt = ti + interval_s
    return np.array(sel, dtype=np.int64), nxt


class ValueProgram:
    """A sample row's doubles as a list of operations on its columns (the Foxglove scene's entities'
    values, ``/tf``'s frames'), run over many rows by one compiled call (``lk_values``). Each
    operation appends doubles: :meth:`copy` the columns' values; :meth:`quaternion` the (x, y, z, w) of
    the rotation matrix in 9 columns (row-major, as :func:`rotation_to_quaternion`); :meth:`arrow` the
    quaternion rotating +x onto the vector in 3 columns and 0.8 L, 0.2 L (L = its length x scale: a
    Foxglove arrow's shaft and head, foxglove_scene._x_to); :meth:`const` fixed values. Its users keep
    their numpy references (the same doubles bit for bit, tests/cosim/test_log_kernel.py)."""

    COPY, QUAT, ARROW, CONST = range(4)

    def __init__(self):
        self._ops: list[int] = []
        self._consts: list[float] = []
        self.nv = 0

    def _open(self) -> None:
        if "_arrays" in self.__dict__ or "_max_col" in self.__dict__:
            raise RuntimeError("a value program is not changed once it has run")

    def copy(self, cols) -> ValueProgram:
        self._open()
        for c in cols:
            self._ops += (self.COPY, int(c))
        self.nv += len(cols)
        return self

    def quaternion(self, cols) -> ValueProgram:
        self._open()
        if len(cols) != 9:
            raise ValueError("a rotation matrix is 9 columns")
        self._ops += (self.QUAT, *map(int, cols))
        self.nv += 4
        return self

    def arrow(self, cols, scale: float) -> ValueProgram:
        self._open()
        if len(cols) != 3:
            raise ValueError("a vector is 3 columns")
        self._ops += (self.ARROW, *map(int, cols), len(self._consts))
        self._consts.append(float(scale))
        self.nv += 6
        return self

    def const(self, values) -> ValueProgram:
        self._open()
        for v in values:
            self._ops += (self.CONST, len(self._consts))
            self._consts.append(float(v))
        self.nv += len(values)
        return self

    def extend(self, other: ValueProgram) -> ValueProgram:
        """This program followed by ``other``'s operations."""
        self._open()
        k = len(self._consts)
        ops, p = other._ops, 0
        while p < len(ops):
            op = ops[p]
            width = {self.COPY: 2, self.QUAT: 10, self.ARROW: 5, self.CONST: 2}[op]
            piece = list(ops[p:p + width])
            if op == self.ARROW:
                piece[4] += k
            elif op == self.CONST:
                piece[1] += k
            self._ops += piece
            p += width
        self._consts += other._consts
        self.nv += other.nv
        return self

    @functools.cached_property
    def _arrays(self) -> tuple[np.ndarray, np.ndarray, int, int]:
        """The operations and constants as arrays, and their addresses (fixed once run)."""
        ops, consts = np.array(self._ops + [0], dtype=np.int64), np.array(self._consts + [0.0], dtype=np.float64)
        return ops, consts, ops.ctypes.data, consts.ctypes.data

    def run(self, block: np.ndarray, rows: np.ndarray | None = None, lk=None) -> np.ndarray | None:
        """(len(rows) or len(block), nv) doubles of the rows ``rows`` of ``block`` (all without), or
        None without the compiled helpers (the caller's reference then). ``lk``: the loaded helpers
        (looked up when not given)."""
        if lk is None:
            lk = log_kernel()
            if lk is None:
                return None
        block, stride = _rows_view(block)
        m = len(block)
        if rows is not None:
            rows = np.ascontiguousarray(rows, dtype=np.int64)
            if len(rows) and (int(rows.min()) < 0 or int(rows.max()) >= m):
                raise IndexError("rows outside the block")
            m = len(rows)
        out = np.empty((m, self.nv))
        if m == 0:
            return out
        if self._max_col >= block.shape[1]:
            raise IndexError(f"column {self._max_col} outside the block's {block.shape[1]}")
        ops, _, ops_addr, consts_addr = self._arrays
        got = lk.values(_address(block), m, stride, 0 if rows is None else _address(rows), ops_addr,
                        len(self._ops), consts_addr, _address(out), self.nv)
        if got != self.nv:
            raise AssertionError(f"value program wrote {got} doubles a row, not {self.nv}")
        return out

    @functools.cached_property
    def _max_col(self) -> int:
        """The largest column the operations read (-1: none)."""
        cols, p, ops = [-1], 0, self._ops
        while p < len(ops):
            op = ops[p]
            n_cols, width = {self.COPY: (1, 2), self.QUAT: (9, 10), self.ARROW: (3, 5), self.CONST: (0, 2)}[op]
            cols += ops[p + 1:p + 1 + n_cols]
            p += width
        return max(cols)


class Composer:
    """Messages of a fixed layout: for each item in turn, the length-delimited field ``tag`` holding
    the message's head (its own bytes: a timestamp, metadata) and then the item's template with the
    sample's doubles written at the item's ``positions`` (byte offsets in the template).
    A Foxglove SceneUpdate is one (items: its entities, field 2), a FrameTransforms batch another
    (items: the frames, field 1). ``compose(heads, vals)``: one message per head, ``vals`` (n, all
    items' doubles in order); by the compiled helper (cosim/log_kernel.c ``lk_compose``) or by
    :meth:`compose_reference` (numpy; the same bytes, tests/cosim/test_log_kernel.py)."""

    def __init__(self, tag: int, templates: list[bytes], positions: list[list[int]]):
        if len(templates) != len(positions) or not templates:
            raise ValueError("one list of positions per template, and at least one template")
        self.tag = int(tag)
        self.sizes = [len(t) for t in templates]
        self.tpl_off = np.concatenate([[0], np.cumsum(self.sizes)]).astype(np.int64)
        self.tpl = np.frombuffer(b"".join(templates), dtype=np.uint8)
        dpos, val_off = [], [0]
        for e, pos in enumerate(positions):
            if any(p < 0 or p + 8 > self.sizes[e] for p in pos):
                raise ValueError(f"template {e}: a double's position outside it")
            dpos += [int(self.tpl_off[e]) + int(p) for p in pos]
            val_off.append(len(dpos))
        self.dpos = np.array(dpos, dtype=np.int64)
        self.val_off = np.array(val_off, dtype=np.int64)
        self.nv = len(dpos)
        self._cols = (self.dpos[:, None] + np.arange(8)[None, :]).reshape(-1)
        self._layouts: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def compose(self, heads: list[bytes], vals: np.ndarray):
        """``Packed`` messages (cosim.mcap_file), one per head, in order."""
        from .mcap_file import Packed
        n = len(heads)
        vals = np.ascontiguousarray(vals, dtype="<f8").reshape(n, self.nv)
        lk = log_kernel()
        if lk is None or n == 0:
            return self.compose_reference(heads, vals)
        hl = np.fromiter(map(len, heads), dtype=np.int64, count=n)
        ho = np.cumsum(hl) - hl
        hb = np.frombuffer(b"".join(heads), dtype=np.uint8)
        k = len(self.sizes)
        cap = int(hl.sum()) * k + n * (k * 11 + int(self.tpl_off[-1]))
        out = np.empty(cap, dtype=np.uint8)
        off = np.empty(n + 1, dtype=np.int64)
        total = lk.compose(n, hb.ctypes.data, ho.ctypes.data, hl.ctypes.data, vals.ctypes.data, self.nv, k,
                           self.tag, self.tpl.ctypes.data, self.tpl_off.ctypes.data, self.dpos.ctypes.data,
                           self.val_off.ctypes.data, out.ctypes.data, off.ctypes.data)
        return Packed(out[:total], off[:-1], np.diff(off))

    def compose_stamped(self, lt: np.ndarray, vals: np.ndarray, texts: list[str] | None = None):
        """:meth:`compose` with the heads made from the log times ``lt`` (ns >= 0): head i = the
        timestamp field of ``lt[i]`` (:func:`timestamp_fields`) and, with ``texts``, the SceneEntity
        metadata ``sim_time_s`` = ``texts[i]`` (:func:`sim_time_field`; texts without spaces). By the
        compiled helper (``lk_compose_stamped``: the heads written in C) or by :meth:`compose` of the
        heads made in Python (the same bytes, tests/cosim/test_log_kernel.py)."""
        n = len(lt)
        lk = log_kernel()
        if lk is None or n == 0:
            heads = timestamp_fields(lt)
            if texts is not None:
                heads = [h + sim_time_field(x) for h, x in zip(heads, texts)]
            return self.compose(heads, vals)
        if texts is not None and len(texts) != n:
            raise ValueError(f"{len(texts)} texts for {n} messages")
        vals = np.ascontiguousarray(vals, dtype="<f8").reshape(n, self.nv)
        return self._compose_c(lk, n, np.ascontiguousarray(lt, dtype=np.int64), vals, 0, None, None,
                               None if texts is None else " ".join(texts).encode())

    def compose_rows(self, lk, program: ValueProgram, block: np.ndarray, log_ns: np.ndarray,
                     rows: np.ndarray | None, text=None):
        """:meth:`compose_stamped` of the rows ``rows`` of ``block`` (all: None), their values made by
        ``program`` in the same call (compiled only: ``lk``, the loaded helpers): the log times
        ``log_ns[rows]``, the metadata texts ``text`` (bytes: one per row, separated by single spaces;
        :data:`REPR_TIMES`: ``sim_time_s`` = repr of each row's column 0, the sample time, written by
        the interpreter's own float repr called from C; None: no metadata)."""
        if text is _REPR and not lk.repr_fns[0]:           # (no interpreter functions: made here)
            t = block[:, 0] if rows is None else block[rows, 0]
            text = " ".join(map(repr, t.tolist())).encode()
        if program.nv != self.nv:
            raise ValueError(f"the program makes {program.nv} doubles, the templates take {self.nv}")
        block, stride = _rows_view(block)
        log_ns = np.ascontiguousarray(log_ns, dtype=np.int64)
        if len(log_ns) != len(block):
            raise ValueError("one log time per row")
        n = len(block) if rows is None else len(rows)
        if n and program._max_col >= block.shape[1]:
            raise IndexError(f"column {program._max_col} outside the block's {block.shape[1]}")
        if rows is not None:
            rows = np.ascontiguousarray(rows, dtype=np.int64)
            if n and (int(rows.min()) < 0 or int(rows.max()) >= len(block)):
                raise IndexError("rows outside the block")
        return self._compose_c(lk, n, log_ns, block, stride, rows, program, text)

    def _compose_c(self, lk, n: int, lt: np.ndarray, vals: np.ndarray, stride: int, rows, program, text):
        from .mcap_file import Packed

        if n == 0:
            return Packed(np.zeros(0, dtype=np.uint8), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
        k = len(self.sizes)
        cap = n * (k * (11 + 16 + 17 + 64) + int(self.tpl_off[-1]))
        out = np.empty(cap, dtype=np.uint8)
        off = np.empty(n + 1, dtype=np.int64)
        tpl, tpl_off, dpos, val_off = self._addr
        scratch = np.empty(max(self.nv, 1))          # a row's values (with a program)
        if program is None:
            prog_addr = n_prog = consts_addr = 0
        else:
            _, _, prog_addr, consts_addr = program._arrays
            n_prog = len(program._ops)
        to_string, mem_free = lk.repr_fns if text is _REPR else (0, 0)
        if text is _REPR:
            text = None
        total = lk.compose_rows(n, _address(lt), 0x0a, text, 0 if text is None else len(text), _address(vals), self.nv,
                                stride, 0 if rows is None else _address(rows), prog_addr, n_prog, consts_addr, k,
                                self.tag, tpl, tpl_off, dpos, val_off, _address(out), cap, _address(off),
                                _address(scratch), to_string, mem_free)
        if total == _FAILED:
            raise ValueError("compose: a text longer than 64 bytes, or too few texts")
        return Packed(out[:total], off[:-1], np.diff(off))

    @functools.cached_property
    def _addr(self) -> tuple[int, int, int, int]:
        """Addresses of the templates, their offsets, the doubles' positions, the items' value offsets."""
        return (self.tpl.ctypes.data, self.tpl_off.ctypes.data, self.dpos.ctypes.data, self.val_off.ctypes.data)

    def _layout(self, lh: int) -> tuple[np.ndarray, np.ndarray]:
        """A message's bytes for heads of ``lh`` bytes, as positions in [head | templates | consts]:
        per item, the tag and the length (consts), the head, the item's template."""
        got = self._layouts.get(lh)
        if got is None:
            idx, consts = [], []
            base = lh + int(self.tpl_off[-1])
            for st, size in zip(self.tpl_off[:-1].tolist(), self.sizes):
                prefix = varint(self.tag) + small_varint(lh + size)
                idx += range(base + len(consts), base + len(consts) + len(prefix))
                consts += prefix
                idx += range(lh)
                idx += range(lh + st, lh + st + size)
            got = self._layouts[lh] = (np.array(idx, dtype=np.intp), np.array(consts, dtype=np.uint8))
        return got

    def compose_reference(self, heads: list[bytes], vals: np.ndarray):
        """:meth:`compose` in numpy: the templates filled as one (n, all templates) array, then the
        messages of each head length by one gather from [head | templates | constants]."""
        from .mcap_file import Packed

        n = len(heads)
        vals = np.ascontiguousarray(vals, dtype="<f8").reshape(n, self.nv)
        filled = np.empty((n, len(self.tpl)), dtype=np.uint8)
        filled[:] = self.tpl
        filled[:, self._cols] = vals.view(np.uint8).reshape(n, -1)
        lens = [len(h) for h in heads]
        starts = np.empty(n, dtype=np.int64)
        lengths = np.empty(n, dtype=np.int64)
        bufs, pos = [], 0
        for lh in sorted(set(lens)):
            rows = [i for i, k in enumerate(lens) if k == lh]
            idx, consts = self._layout(lh)
            m = len(rows)
            src = np.empty((m, lh + len(self.tpl) + len(consts)), dtype=np.uint8)
            src[:, :lh] = np.frombuffer(b"".join([heads[i] for i in rows]), dtype=np.uint8).reshape(m, lh)
            src[:, lh:lh + len(self.tpl)] = filled[rows]
            src[:, lh + len(self.tpl):] = consts
            bufs.append(src.take(idx, axis=1).reshape(-1))
            w = len(idx)
            starts[rows] = pos + np.arange(m, dtype=np.int64) * w
            lengths[rows] = w
            pos += m * w
        data = np.concatenate(bufs) if len(bufs) > 1 else (bufs[0] if bufs else np.empty(0, dtype=np.uint8))
        return Packed(data, starts, lengths)


class _FrameCodec:
    """Fixed tail of a FrameTransform (frame ids, translation, rotation) as a numpy record."""

    SLOTS = ("tx", "ty", "tz", "qx", "qy", "qz", "qw")

    def __init__(self, parent: str, child: str):
        head = _len_field(2, parent.encode()) + _len_field(3, child.encode())
        # translation: tag 0x22, 27 bytes = 3 x (tag + f8); rotation: tag 0x2a, 36 bytes = 4 x (tag + f8)
        segments = [
            head + b"\x22\x1b\x09", "tx", b"\x11", "ty", b"\x19", "tz",
            b"\x2a\x24\x09", "qx", b"\x11", "qy", b"\x19", "qz", b"\x21", "qw",
        ]
        fields, consts = [], {}
        for i, seg in enumerate(segments):
            if isinstance(seg, bytes):
                fields.append((f"c{i}", np.uint8, (len(seg),)))
                consts[f"c{i}"] = np.frombuffer(seg, dtype=np.uint8)
            else:
                fields.append((seg, "<f8"))
        self.dtype = np.dtype(fields)
        self.consts = consts
        # the tail as a Composer template: the constants, zeros where the 7 doubles go
        tail = np.zeros(1, dtype=self.dtype)
        for name, c in consts.items():
            tail[name] = c
        self.template = tail.tobytes()
        self.positions = [self.dtype.fields[name][1] for name in self.SLOTS]

    def encode(self, translation: np.ndarray, quat_xyzw: np.ndarray) -> bytes:
        n = len(translation)
        buf = np.empty(n, dtype=self.dtype)
        for name, c in self.consts.items():
            buf[name] = c
        for j, name in enumerate(self.SLOTS[:3]):
            buf[name] = translation[:, j]
        for j, name in enumerate(self.SLOTS[3:]):
            buf[name] = quat_xyzw[:, j]
        return buf.tobytes()


def rotation_to_quaternion(R: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotation matrices (parent <- child) -> (n, 4) unit quaternions (x, y, z, w), w >= 0.
    Shepperd's method: each row uses the best-conditioned of the four formulas. Computed by the
    logger's compiled helper (cosim/log_kernel.c, ``lk_quaternions``: the same doubles as
    :func:`rotation_to_quaternion_reference`, tests/cosim/test_log_kernel.py), else by the reference."""
    lk = log_kernel()
    if lk is None:
        return rotation_to_quaternion_reference(R)
    R = np.ascontiguousarray(np.asarray(R, dtype=np.float64).reshape(-1, 3, 3))
    q = np.empty((len(R), 4))
    if len(R):
        lk.quaternions(R.ctypes.data, len(R), 9, q.ctypes.data)
    return q


def rotation_to_quaternion_reference(R: np.ndarray) -> np.ndarray:
    """:func:`rotation_to_quaternion` in numpy (the reference of the compiled helper)."""
    R = np.asarray(R, dtype=float).reshape(-1, 3, 3)
    m00, m01, m02 = R[:, 0, 0], R[:, 0, 1], R[:, 0, 2]
    m10, m11, m12 = R[:, 1, 0], R[:, 1, 1], R[:, 1, 2]
    m20, m21, m22 = R[:, 2, 0], R[:, 2, 1], R[:, 2, 2]
    diag = np.stack([m00 + m11 + m22, m00, m11, m22], axis=1)
    choice = np.argmax(np.nan_to_num(diag, nan=-np.inf), axis=1)
    q = np.empty((len(R), 4))
    with np.errstate(invalid="ignore", divide="ignore"):
        # each candidate is 4 q_i^2 = s^2 for the largest component i, the others from off-diagonals
        s = np.sqrt(np.maximum(1.0 + diag[:, 0], 0.0)) * 2.0        # w largest
        cand_w = np.stack([(m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25 * s], axis=1)
        s = np.sqrt(np.maximum(1.0 + m00 - m11 - m22, 0.0)) * 2.0   # x largest
        cand_x = np.stack([0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s], axis=1)
        s = np.sqrt(np.maximum(1.0 + m11 - m00 - m22, 0.0)) * 2.0   # y largest
        cand_y = np.stack([(m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s], axis=1)
        s = np.sqrt(np.maximum(1.0 + m22 - m00 - m11, 0.0)) * 2.0   # z largest
        cand_z = np.stack([(m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s], axis=1)
        cands = np.stack([cand_w, cand_x, cand_y, cand_z], axis=0)
        q[:] = cands[choice, np.arange(len(R))]
        q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 3] < 0] *= -1.0
    return q


