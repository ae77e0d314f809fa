"""A :class:`~golfsim.cosim.scene_items.Scene` as ``foxglove.SceneUpdate`` messages in the MCAP log.

A :class:`~golfsim.cosim.mcap_log.ChannelWriter` of the logger (generic: it knows scene items, not golf).
At every sample of a component, one ``SceneUpdate`` on ``/scene`` replaces the entities of the items
that component draws (entity id = item entity, frame = ``frame_id``, the scene's Y-up world):

- LineStrip -> a ``LinePrimitive`` (LINE_STRIP) through its points; a negative radius is a
  screen-space width (``scale_invariant``, |radius| x 2 px, as in the rerun replay);
- Points -> one ``SpherePrimitive`` per point (diameter 2 x radius);
- Body -> a ``CubePrimitive`` posed by the body's position and rotation (size 2 x half sizes);
- Arrow -> an ``ArrowPrimitive`` from the origin along the vector x scale (shaft 80 %, head 20 %);
- Trail -> a ``LinePrimitive`` of the path so far, re-sent every ``trail_interval_s`` of simulated
  time and at the end (at most ``max_points`` points, evenly subsampled).

Every entity carries its simulation time as metadata ``sim_time_s`` (the log time is the run's
wall-clock origin + it). Items whose component or variables are missing are skipped (``skipped``).

Rate: at most one update per ``min_interval_s`` (default 1 ms) of simulated time per component
(the samples come every 0.2 ms in a drive; 1 ms of the swing is 10 ms at the 0.1x playback a swing
is watched at, faster than a display refreshes), which keeps the logging cost small.

Hot path: each entity's message is built once with the official ``foxglove_schemas_protobuf``
classes, with a distinct sentinel in every variable double; the sentinels' byte offsets make it a
fixed template, and a component's entities are one :class:`~golfsim.cosim.mcap_layout.Composer`
with one :class:`~golfsim.cosim.mcap_layout.ValueProgram` (the entities' doubles from a sample row):
a block of samples becomes its SceneUpdates in one compiled call (cosim/log_kernel.c
``lk_scene_batch``: the rate's selection, the values, the heads with the timestamp and ``sim_time_s``
written by the interpreter's own float repr), packed in one buffer; the trail's messages likewise
(``lk_trail``). Without the compiled helpers the same bytes come from the numpy and Python
references (``_scene_updates``, ``_TrailState.encode_reference``; tests/cosim/test_log_kernel.py).
"""
from __future__ import annotations

import ctypes

import numpy as np

from .mcap_file import Packed
from .mcap_layout import (
    _FAILED,
    REPR_TIMES,
    Composer,
    ValueProgram,
    _address,
    _rows_view,
    _select_c,
    _timestamp_field,
    foxglove_schema,
    rotation_to_quaternion,
    select_reference,
    sim_time_field,
    small_varint,
    timestamp_fields,
)
from .mcap_log import ChannelWriter, WriterContext
from .native import log_kernel
from .scene_items import Arrow, Body, LineStrip, Points, Scene, Trail, item_names

SCENE_TOPIC = "/scene"
_SENTINEL0 = 1.0e300              # sentinel doubles: 1e300 * (1 + j / 4096), j = 0, 1, ... (never a real value)


def _len(tag: int, payload: bytes) -> bytes:
    return _BYTE[tag] + small_varint(len(payload)) + payload


_MD_KEY = b"\x0a\x0asim_time_s\x12"
_BYTE = [bytes((i,)) for i in range(128)]


def _metadata_field(t: float) -> bytes:
    """SceneEntity field 6 (KeyValuePair key 1, value 2): sim_time_s = repr(t) (< 32 characters)."""
    return sim_time_field(repr(float(t)))


def _rgba(color, alpha: float = 1.0):
    from foxglove_schemas_protobuf.Color_pb2 import Color
    return Color(r=color[0] / 255.0, g=color[1] / 255.0, b=color[2] / 255.0, a=alpha)


class _Sentinels:
    def __init__(self):
        self.values: list[float] = []

    def next(self) -> float:
        v = _SENTINEL0 * (1.0 + len(self.values) / 4096.0)
        self.values.append(v)
        return v

    def put_vec(self, msg, n: int = 3) -> None:
        for axis in "xyzw"[:n]:
            setattr(msg, axis, self.next())


class _EntityCodec:
    """One item's SceneEntity as a fixed template (without timestamp and metadata) + the function
    giving its variable doubles, in template order, for a block of samples (numpy), and the same as a
    :class:`ValueProgram` (compiled; the same doubles, tests/cosim/test_log_kernel.py)."""

    def __init__(self, entity_msg, sentinels: _Sentinels, values, program: ValueProgram):
        self.template = entity_msg.SerializeToString()
        offsets = []
        for v in sentinels.values:
            pat = np.float64(v).tobytes()
            at = self.template.find(pat)
            if at < 0 or self.template.find(pat, at + 1) >= 0:
                raise AssertionError(f"scene template: sentinel {v!r} found {0 if at < 0 else 2}+ times")
            offsets.append(at)
        self.offsets = np.array(offsets, dtype=np.intp)
        self.size = len(self.template)
        self.values = values             # block (n, 1 + n_signals) -> (n, len(offsets)) float64
        if program.nv != len(offsets):
            raise AssertionError(f"scene template: {len(offsets)} doubles, its program {program.nv}")
        self.program = program


class _ComponentCodec:
    """All entity templates of one component side by side, as one :class:`Composer` (SceneUpdate
    field 2 per entity): one call per batch (numpy's per-call cost dominates at the logger's batch
    sizes)."""

    def __init__(self, codecs: list[_EntityCodec]):
        self.codecs = codecs
        self.composer = Composer(0x12, [c.template for c in codecs], [c.offsets.tolist() for c in codecs])
        self.program = ValueProgram()
        for c in codecs:
            self.program.extend(c.program)

    def values(self, block: np.ndarray) -> np.ndarray:
        """(n, every entity's doubles in template order), numpy (the reference of ``program``)."""
        return np.hstack([c.values(block) for c in self.codecs])

    def updates(self, lk, block: np.ndarray, log_ns: np.ndarray, rows: np.ndarray | None) -> Packed:
        """The SceneUpdates of the rows ``rows`` of the block (all: None): compiled (``lk``, the loaded
        helpers: the entities' values by ``program`` and the messages with their heads, timestamp and
        ``sim_time_s`` = repr of the sample time, in one call, :meth:`Composer.compose_rows`), or
        :func:`_scene_updates` (``lk`` None)."""
        if lk is None:
            sb, sl = (block, log_ns) if rows is None else (block[rows], log_ns[rows])
            return _scene_updates(self, sb, sl)
        return self.composer.compose_rows(lk, self.program, block, log_ns, rows, REPR_TIMES)

    def batch(self, lk, block: np.ndarray, log_ns: np.ndarray, nxt: float, interval_s: float
              ) -> tuple[np.ndarray, float, Packed]:
        """(the log times of the rows drawn, the next instant, their SceneUpdates) of a block in one compiled call
        (``lk_scene_batch``: at most one per ``interval_s`` > 0 from ``nxt`` on, as
        :func:`~golfsim.cosim.mcap_layout.select`; every row with 0); needs the interpreter's repr
        functions (``lk.repr_fns``)."""
        block, stride = _rows_view(block)
        log_ns = np.ascontiguousarray(log_ns, dtype=np.int64)
        n = len(block)
        if len(log_ns) != n:
            raise ValueError(f"{len(log_ns)} log times for {n} rows")
        cfg, cfg_addr, per_msg, scratch_addr = self._compiled(lk)
        res = np.empty(4 * n + 1, dtype=np.int64)     # rows, starts (and the end), lengths, log times
        cap = n * per_msg
        out = np.empty(max(cap, 1), dtype=np.uint8)
        nx = ctypes.c_double(nxt)
        m = lk.scene_batch(cfg_addr, _address(block), n, stride, block.shape[1], _address(log_ns), interval_s > 0,
                           ctypes.byref(nx), interval_s, _address(res), _address(out), cap, scratch_addr)
        if m == _FAILED:
            raise AssertionError("scene batch: a column outside the block, or the messages did not fit")
        return (res[3 * n + 1:3 * n + 1 + m], nx.value,
                Packed(out[:int(res[n + m])], res[n:n + m], res[2 * n + 1:2 * n + 1 + m]))

    def _compiled(self, lk) -> tuple[np.ndarray, int, int, int]:
        """lk_scene_batch's configuration (its addresses: the composer's and the program's arrays, the
        repr functions), its address, a message's largest size, a row's scratch values' address."""
        got = self.__dict__.get("_cfg")
        if got is None or got[4] is not lk:
            comp, prog = self.composer, self.program
            tpl, tpl_off, dpos, val_off = comp._addr
            _, _, prog_addr, consts_addr = prog._arrays
            cfg = np.array([0x0a, comp.nv, len(comp.sizes), comp.tag, tpl, tpl_off, dpos, val_off, prog_addr,
                            len(prog._ops), consts_addr, *lk.repr_fns, prog._max_col], dtype=np.int64)
            scratch = np.empty(max(comp.nv, 1))
            self._scratch = scratch
            per_msg = len(comp.sizes) * (11 + 16 + 17 + 64) + int(comp.tpl_off[-1])
            got = self._cfg = (cfg, cfg.ctypes.data, per_msg, scratch.ctypes.data, lk)
        return got[:4]


_CC: dict[tuple[int, ...], _ComponentCodec] = {}


def _component_codec(codecs: list[_EntityCodec]) -> _ComponentCodec:
    """The entity codecs' :class:`_ComponentCodec`, built once per process (the codecs are too)."""
    key = tuple(map(id, codecs))
    got = _CC.get(key)
    if got is None:              # (a cached one keeps its codecs alive: their ids are not reused)
        if len(_CC) > 64:
            _CC.clear()
        got = _CC[key] = _ComponentCodec(codecs)
    return got


def _scene_updates(cc: _ComponentCodec, sb: np.ndarray, sl: np.ndarray) -> Packed:
    """One SceneUpdate per sample row: per entity, field 2 (entities) = tag, length, the entity's
    timestamp and metadata (the same head for all of a message's entities) and its template with
    the sample's values (``cc.composer``), the messages packed one after the other (the Python
    reference of :meth:`_ComponentCodec.updates`)."""
    key = _MD_KEY
    heads = [b"".join((ts, b"\x32", _BYTE[len(v) + 14], key, _BYTE[len(v)], v))   # = ts + _metadata_field(t)
             for ts, v in zip(timestamp_fields(sl), [repr(t).encode() for t in sb[:, 0].tolist()])]
    return cc.composer.compose(heads, cc.values(sb))


def _x_to(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) vectors -> (quaternions x, y, z, w rotating +x onto each, lengths). A zero vector gives
    the identity; a vector along -x a half turn about z."""
    length = np.linalg.norm(v, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = v / length[:, None]
    q = np.stack([np.zeros(len(v)), -u[:, 2], u[:, 1], 1.0 + u[:, 0]], axis=1)   # x × u, 1 + x·u
    norm = np.linalg.norm(q, axis=1)
    bad = ~(norm > 1e-9)
    q[bad] = (0.0, 0.0, 1.0, 0.0)
    q[~bad] /= norm[~bad, None]
    q[length == 0] = (0.0, 0.0, 0.0, 1.0)
    return q, length


_POINT_DTYPE = np.dtype([("t1", "u1", 3), ("x", "<f8"), ("t2", "u1"), ("y", "<f8"), ("t3", "u1"), ("z", "<f8")])


class _TrailState:
    def __init__(self, item: Trail, cols: list[int], frame_id: str, interval_s: float):
        from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
        from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity

        self.item, self.cols, self.interval_s = item, cols, interval_s
        heads = _TRAIL_HEADS.get((item, frame_id))
        if heads is None:
            line = LinePrimitive(type=LinePrimitive.LINE_STRIP, thickness=2.0 * abs(item.radius),
                                 scale_invariant=item.radius < 0, color=_rgba(item.color))
            line.pose.orientation.w = 1.0
            if len(_TRAIL_HEADS) > 64:
                _TRAIL_HEADS.clear()
            heads = _TRAIL_HEADS[(item, frame_id)] = (
                SceneEntity(frame_id=frame_id, id=item.entity).SerializeToString(), line.SerializeToString())
        self.head, self.line_head = heads
        self.points: list[np.ndarray] = []
        self.point_records = bytearray()
        self.times: list[np.ndarray] = []
        self.next_t = -np.inf
        self.last: tuple[int, float] | None = None       # (log ns, t) of the last sample seen
        self.sent_last = True
        self.point_dtype = _POINT_DTYPE

    def records(self, pts: np.ndarray) -> bytes:
        """The points as LinePrimitive.points records (field 5: Point3 of 27 bytes, x y z fields 1-3)."""
        rec = np.empty(len(pts), dtype=self.point_dtype)
        rec["t1"] = (0x2A, 0x1B, 0x09)
        rec["t2"], rec["t3"] = 0x11, 0x19
        rec["x"], rec["y"], rec["z"] = pts[:, 0], pts[:, 1], pts[:, 2]
        return rec.tobytes()

    def message(self, pts: np.ndarray, lt: int, t: float, records: bytes | None = None) -> bytes:
        """The trail through ``pts`` (``records``: their records already, when not subsampled)."""
        if len(pts) > self.item.max_points:
            pts = pts[np.unique(np.linspace(0, len(pts) - 1, self.item.max_points).round().astype(int))]
            records = None
        line = self.line_head + (records if records is not None else self.records(pts))
        entity = self.head + _timestamp_field(lt) + _metadata_field(t) + _len(0x5A, line)   # lines: field 11
        return _len(0x12, entity)                # SceneUpdate.entities: field 2

    def encode(self, block: np.ndarray, log_ns: np.ndarray, lk=False) -> tuple[np.ndarray, Packed]:
        """The trail's messages due in this block (their log times, the messages packed): compiled
        (``lk_select_sorted``, ``lk_trail``: the messages below ``max_points`` written in C from the
        points' records so far), or :meth:`encode_reference` (the same bytes). ``lk``: the loaded
        helpers, None for the reference (looked up when not given)."""
        if lk is False:
            lk = log_kernel()
        if lk is None:
            return self.encode_reference(block, log_ns)
        block, stride = _rows_view(block)
        log_ns = np.ascontiguousarray(log_ns, dtype=np.int64)
        n_before = self.n_points
        self._add_points(block)
        n = len(block)
        sel = np.empty(n, dtype=np.int64)
        nx = ctypes.c_double(self.next_t)
        m = lk.select_sorted(block.ctypes.data, n, stride, ctypes.byref(nx), self.interval_s, sel.ctypes.data)
        self.next_t = nx.value
        sel = sel[:m]
        self.last = (int(log_ns[-1]), float(block[-1, 0]))
        lts = log_ns[sel]
        self.sent_last = m > 0 and int(lts[-1]) == self.last[0]
        if m == 0:
            return lts, Packed(b"", np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
        # below max_points: in C; beyond (subsampled, each its own points): by message()
        m_c = int(np.searchsorted(sel, self.item.max_points - n_before, side="left"))   # n_pts <= max_points
        w = self.point_dtype.itemsize
        parts_c = None
        if m_c:
            to_string, mem_free = lk.repr_fns     # sim_time_s: repr by the interpreter's function, from C
            text = None if to_string else " ".join(map(repr, block[sel[:m_c], 0].tolist())).encode()
            n_last = n_before + int(sel[m_c - 1]) + 1
            cap = m_c * (len(self.head) + len(self.line_head) + 128 + n_last * w)
            out = np.empty(cap, dtype=np.uint8)
            off = np.empty(m_c + 1, dtype=np.int64)
            recs = np.frombuffer(self.point_records, dtype=np.uint8)
            total = lk.trail(m_c, sel.ctypes.data, log_ns.ctypes.data, text, 0 if text is None else len(text), n_before,
                             self.head, len(self.head), self.line_head, len(self.line_head), recs.ctypes.data, w,
                             out.ctypes.data, cap, off.ctypes.data, block.ctypes.data, stride, to_string, mem_free)
            del recs                                 # no view of the records left (they grow next time)
            if total == _FAILED:
                raise AssertionError("the trail's messages did not fit their buffer")
            parts_c = (out[:total], off)
        if m_c == m:
            data, off = parts_c
            return lts, Packed(data, off[:-1], np.diff(off))
        allp = np.concatenate(self.points)
        msgs = [self.message(allp[:n_before + int(i) + 1], int(log_ns[i]), ti)
                for i, ti in zip(sel[m_c:].tolist(), block[sel[m_c:], 0].tolist())]
        ln = np.array(([] if parts_c is None else np.diff(parts_c[1]).tolist()) + list(map(len, msgs)), dtype=np.int64)
        data = b"".join(([] if parts_c is None else [parts_c[0].tobytes()]) + msgs)
        return lts, Packed(data, np.cumsum(ln) - ln, ln)

    @property
    def n_points(self) -> int:
        return len(self.point_records) // self.point_dtype.itemsize

    def _add_points(self, block: np.ndarray) -> np.ndarray:
        p = block[:, self.cols]
        self.points.append(p.copy())
        self.point_records += self.records(p)       # every point's record so far, in order
        return p

    def encode_reference(self, block: np.ndarray, log_ns: np.ndarray) -> tuple[np.ndarray, Packed]:
        """:meth:`encode` in Python: each message joined once from its parts (the points' records as
        views of the records so far, not copied per message)."""
        p = self._add_points(block)
        t = block[:, 0]
        lts, parts, lengths = [], [], []
        allp = None
        w = self.point_dtype.itemsize
        n_before = sum(len(x) for x in self.points) - len(p)
        recs = memoryview(self.point_records)
        i = int(np.searchsorted(t, self.next_t, side="left"))    # samples are in time order
        while i < len(t):
            lt, ti = int(log_ns[i]), float(t[i])
            lts.append(lt)
            n_pts = n_before + i + 1
            if n_pts > self.item.max_points:          # subsampled: its own records
                if allp is None:
                    allp = np.concatenate(self.points)
                msg = self.message(allp[:n_pts], lt, ti)
                parts.append(msg)
                lengths.append(len(msg))
            else:
                # = self.message(pts, lt, ti, records): field 2 (entity) = head, timestamp, metadata,
                # field 11 (line) = the line's head and the points' records
                n_line = len(self.line_head) + n_pts * w
                ts, md, vl = _timestamp_field(lt), _metadata_field(ti), small_varint(n_line)
                n_ent = len(self.head) + len(ts) + len(md) + 1 + len(vl) + n_line
                ve = small_varint(n_ent)
                parts += (b"\x12", ve, self.head, ts, md, b"\x5a", vl, self.line_head, recs[:n_pts * w])
                lengths.append(1 + len(ve) + n_ent)
            self.next_t = ti + self.interval_s
            # the next sample at or after next_t, and after this one (trail_interval_s = 0: every sample)
            i = max(i + 1, int(np.searchsorted(t, self.next_t, side="left")))
        data = b"".join(parts)
        del parts, recs                              # no view of the records left (they grow next time)
        self.last = (int(log_ns[-1]), float(t[-1]))
        self.sent_last = bool(lts) and lts[-1] == self.last[0]
        ln = np.array(lengths, dtype=np.int64)
        return np.array(lts, dtype=np.int64), Packed(data, np.cumsum(ln) - ln, ln)

    def finish(self) -> tuple[list[int], list[bytes]]:
        if self.sent_last or self.last is None:
            return [], []
        self.sent_last = True
        return [self.last[0]], [self.message(np.concatenate(self.points), *self.last)]


#: entity codecs by (item, frame id, the item's columns): immutable once built
_CODECS: dict[tuple, _EntityCodec] = {}
#: FoxgloveSceneWriter._plan's results by (scene items, frame id, components, their signals)
_PLANS: dict[tuple, tuple] = {}
#: a trail's entity head and line head by (item, frame id)
_TRAIL_HEADS: dict[tuple, tuple[bytes, bytes]] = {}


class FoxgloveSceneWriter(ChannelWriter):
    """Writes ``scene`` as foxglove.SceneUpdate messages on ``topic`` (see the module docstring)."""

    def __init__(self, scene: Scene, topic: str = SCENE_TOPIC, frame_id: str = "world",
                 min_interval_s: float = 0.001, trail_interval_s: float = 0.05):
        if not min_interval_s >= 0 or not trail_interval_s >= 0:
            raise ValueError("min_interval_s and trail_interval_s must be >= 0 s")
        self.scene, self.topic, self.frame_id = scene, topic, frame_id
        self.min_interval_s = float(min_interval_s)
        self.trail_interval_s = float(trail_interval_s)
        self._next_t: dict[int, float] = {}
        self.skipped: list[tuple[str, str]] = []
        self._codecs: dict = {}            # component index -> _ComponentCodec
        self._trails: dict[int, list[_TrailState]] = {}
        self._channel = 0

    def start(self, ctx: WriterContext) -> None:
        from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

        self._channel = ctx.register_channel(self.topic, foxglove_schema(SceneUpdate), {"golfsim.kind": "scene"})
        # what the scene draws from which columns: the same for every run of the same components and
        # signals (a session's drives), so planned once per process
        key = (self.scene.items, self.frame_id, tuple(ctx.components), tuple(map(tuple, ctx.signal_names)))
        plan = _PLANS.get(key)
        if plan is None:
            if len(_PLANS) > 32:
                _PLANS.clear()
            plan = _PLANS[key] = self._plan(ctx)
        codecs, trails, skipped = plan
        self.skipped += skipped
        self._codecs = dict(codecs)
        for k, item, cols in trails:
            self._trails.setdefault(k, []).append(_TrailState(item, cols, self.frame_id, self.trail_interval_s))

    def _plan(self, ctx: WriterContext) -> tuple[dict[int, _ComponentCodec], list[tuple], list[tuple[str, str]]]:
        """(component -> its entities' codec, the trails (component, item, point columns), the items
        skipped and why) of this scene in the run ``ctx`` describes."""
        by_name = {c: k for k, c in enumerate(ctx.components)}
        columns: dict[int, dict[str, int]] = {}
        codecs: dict[int, list[_EntityCodec]] = {}
        trails, skipped = [], []
        for item in self.scene.items:
            k = by_name.get(item.component)
            if k is None:
                skipped.append((item.entity, f"component {item.component!r} not in the run"))
                continue
            cols = columns.get(k)
            if cols is None:
                cols = columns[k] = ctx.columns(k)
            names = item_names(item)
            missing = [n for n in names if n not in cols]
            if missing:
                skipped.append((item.entity, f"{item.component} lacks {', '.join(missing[:4])}"))
                continue
            if isinstance(item, Trail):
                trails.append((k, item, [cols[n] for n in item.point]))
            else:
                key = (item, self.frame_id, tuple(cols[n] for n in names))
                codec = _CODECS.get(key)       # built once per process (a session's drives share them)
                if codec is None:
                    if len(_CODECS) > 256:
                        _CODECS.clear()
                    codec = _CODECS[key] = self._codec(item, cols)
                codecs.setdefault(k, []).append(codec)
        return {k: _component_codec(c) for k, c in codecs.items()}, trails, skipped

    def _codec(self, item, cols: dict[str, int]) -> _EntityCodec:
        from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
        from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity

        s = _Sentinels()
        ent = SceneEntity(frame_id=self.frame_id, id=item.entity)
        if isinstance(item, LineStrip):
            line = ent.lines.add(type=LinePrimitive.LINE_STRIP, thickness=2.0 * abs(item.radius),
                                 scale_invariant=item.radius < 0, color=_rgba(item.color))
            line.pose.orientation.w = 1.0
            for _ in item.points:
                s.put_vec(line.points.add())
            idx = [cols[n] for p in item.points for n in p]
            return _EntityCodec(ent, s, lambda b, idx=idx: b[:, idx], ValueProgram().copy(idx))
        if isinstance(item, Points):
            d = 2.0 * item.radius
            for _ in item.points:
                sp = ent.spheres.add(color=_rgba(item.color))
                s.put_vec(sp.pose.position)
                sp.pose.orientation.w = 1.0
                sp.size.x = sp.size.y = sp.size.z = d
            idx = [cols[n] for p in item.points for n in p]
            return _EntityCodec(ent, s, lambda b, idx=idx: b[:, idx], ValueProgram().copy(idx))
        if isinstance(item, Body):
            cube = ent.cubes.add(color=_rgba(item.color))
            s.put_vec(cube.pose.position)
            s.put_vec(cube.pose.orientation, 4)
            cube.size.x, cube.size.y, cube.size.z = (2.0 * h for h in item.half_size)
            pos = [cols[n] for n in item.position]
            rot = [cols[n] for n in item.rotation]
            return _EntityCodec(ent, s, lambda b: np.hstack(
                [b[:, pos], rotation_to_quaternion(b[:, rot].reshape(len(b), 3, 3))]),
                ValueProgram().copy(pos).quaternion(rot))
        if isinstance(item, Arrow):
            arrow = ent.arrows.add(shaft_diameter=2.0 * item.radius, head_diameter=4.0 * item.radius,
                                   color=_rgba(item.color))
            s.put_vec(arrow.pose.position)
            s.put_vec(arrow.pose.orientation, 4)
            arrow.shaft_length = s.next()
            arrow.head_length = s.next()
            org = [cols[n] for n in item.origin]
            vec_ = [cols[n] for n in item.vector]
            scale = item.scale

            def arrow_values(b):
                q, length = _x_to(b[:, vec_])
                L = (length * scale)[:, None]
                return np.hstack([b[:, org], q, 0.8 * L, 0.2 * L])
            return _EntityCodec(ent, s, arrow_values, ValueProgram().copy(org).arrow(vec_, scale))
        raise TypeError(f"unknown scene item {item!r}")

    def encode(self, k: int, block: np.ndarray, log_ns: np.ndarray) -> list:
        """Component k's SceneUpdates of the block (at most one per ``min_interval_s``: the first sample
        at or after the next instant, :func:`~golfsim.cosim.mcap_layout.select`) and its trails'."""
        lk = log_kernel()
        out = []
        codecs = self._codecs.get(k)
        if codecs and lk is not None and lk.repr_fns[0]:    # one compiled call
            lts, nxt, msgs = codecs.batch(lk, block, log_ns, self._next_t.get(k, -np.inf), self.min_interval_s)
            if self.min_interval_s > 0:
                self._next_t[k] = nxt
            if len(lts):
                out.append((self._channel, lts, msgs))
            codecs = None
        if codecs:
            rows = None                     # the samples drawn (None: all)
            if self.min_interval_s > 0:       # at most one update per min_interval_s of simulated time
                nxt = self._next_t.get(k, -np.inf)
                rows, self._next_t[k] = (select_reference(block[:, 0], nxt, self.min_interval_s) if lk is None
                                         else _select_c(lk, block[:, 0], nxt, self.min_interval_s, 0.0))
                if len(rows) == len(block):
                    rows = None
            if rows is None or len(rows):
                msgs = codecs.updates(lk, block, log_ns, rows)
                if len(msgs.lengths):
                    out.append((self._channel, log_ns if rows is None else log_ns[rows], msgs))
        for tr in self._trails.get(k, ()):
            lts, msgs = tr.encode(block, log_ns, lk)
            if len(lts):
                out.append((self._channel, lts, msgs))
        return out

    def finish(self) -> list:
        out = []
        for trails in self._trails.values():
            for tr in trails:
                lts, msgs = tr.finish()
                if msgs:
                    out.append((self._channel, np.array(lts, dtype=np.int64), msgs))
        return out




__all__ = ["FoxgloveSceneWriter", "SCENE_TOPIC"]
