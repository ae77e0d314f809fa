"""The MCAP logger's compiled helpers (cosim/log_kernel.c) against their Python references, and a
drive's log written with them against the same drive's log written by the references: the same
messages, in the same order (docs/performance.md). Each comparison is exact (bytes, or doubles bit
for bit): the helpers do the references' operations in their order, so nothing may differ."""
from __future__ import annotations

import numpy as np
import pytest
from mcap.reader import make_reader

from golfsim.cosim import native
from golfsim.cosim.mcap_file import (
    Packed,
    _gather_reference,
    _Segments,
    channel_record,
    chunk_index_record,
    metadata_record,
    schema_record,
)
from golfsim.cosim.mcap_layout import Composer, rotation_to_quaternion, rotation_to_quaternion_reference, small_varint

lk = native.log_kernel()
needs_kernel = pytest.mark.skipif(lk is None, reason="the logger's compiled helpers are not built")


@needs_kernel
def test_gather_is_the_references_bytes():
    rng = np.random.default_rng(7)
    seg = _Segments([])
    sources = [seg.source(rng.integers(0, 256, n).astype(np.uint8)) for n in (1000, 31 * 50, 7)]
    m = 200
    src_h = rng.choice(sources, m)
    h_off = np.array([rng.integers(0, len(seg.sources[s]) - 31) if len(seg.sources[s]) > 31 else 0 for s in src_h])
    h_len = np.array([min(31, len(seg.sources[s])) for s in src_h])
    d_off = rng.integers(0, 900, m)
    d_len = rng.integers(0, 100, m)            # empty segments too
    for i in range(m):
        seg.add(int(src_h[i]), h_off[i:i + 1], h_len[i], sources[0], d_off[i:i + 1], d_len[i:i + 1])
    order = rng.permutation(m)
    (srcs, src, off, addr, ln), rec = seg.arrays(order)
    total = int(rec.sum())
    a, b = np.zeros(total + 8, dtype=np.uint8), np.zeros(total + 8, dtype=np.uint8)
    assert lk.gather(a.ctypes.data, len(addr), addr.ctypes.data, ln.ctypes.data) == total
    assert _gather_reference(b, srcs, src, off, ln) == total
    assert a.tobytes() == b.tobytes()
    # and both are the segments as Python slices them
    expect = b"".join(srcs[s][o:o + n].tobytes() for s, o, n in zip(src.tolist(), off.tolist(), ln.tolist()))
    assert a[:total].tobytes() == expect


@needs_kernel
def test_quaternions_are_the_references_doubles():
    from scipy.spatial.transform import Rotation
    rng = np.random.default_rng(3)
    R = Rotation.random(20000, random_state=5).as_matrix()
    special = [np.eye(3), -np.eye(3), np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1]),
               np.full((3, 3), np.nan), np.full((3, 3), np.inf), np.zeros((3, 3))]
    all_ = np.concatenate([R, R + rng.normal(size=R.shape) * 1e-3, rng.normal(size=(2000, 3, 3)) * 3,
                           np.array(special)])
    got, ref = rotation_to_quaternion(all_), rotation_to_quaternion_reference(all_)
    assert got.view(np.uint64).tobytes() == ref.view(np.uint64).tobytes()     # bit for bit, NaNs alike
    # a strided input (a view of every second matrix) is read as its values
    assert np.array_equal(rotation_to_quaternion(all_[::2]), ref[::2], equal_nan=True)


def _messages(p: Packed) -> list[bytes]:
    data = bytes(np.asarray(p.data, dtype=np.uint8)) if not isinstance(p.data, bytes) else p.data
    return [data[s:s + n] for s, n in zip(p.starts.tolist(), p.lengths.tolist())]


@needs_kernel
def test_compose_is_the_references_bytes():
    """Random templates (sizes either side of a 1-byte varint's 127), doubles at random places,
    heads of mixed lengths (the reference groups them by length): the same messages."""
    rng = np.random.default_rng(11)
    templates, positions = [], []
    for size in (9, 60, 140, 300):
        templates.append(rng.integers(0, 256, size).astype(np.uint8).tobytes())
        positions.append(sorted(rng.choice(size - 8, size=min(5, (size - 8) // 8), replace=False).tolist()))
    positions[1] = positions[1][::-1]                           # any order within an item
    comp = Composer(0x12, templates, positions)
    n = 57
    heads = [rng.integers(0, 256, k).astype(np.uint8).tobytes() for k in rng.choice([3, 12, 13, 130], n)]
    vals = rng.normal(size=(n, comp.nv)) * 10.0 ** rng.integers(-300, 300, (n, comp.nv))
    vals[0, 0] = np.nan
    got = comp.compose(heads, vals)
    ref = comp.compose_reference(heads, vals)
    assert _messages(got) == _messages(ref)
    # one message by hand: per item, tag, varint length, head, template with its doubles
    t = [bytearray(x) for x in templates]
    j = 0
    for e, pos in enumerate(positions):
        for p in pos:
            t[e][p:p + 8] = vals[5, j].tobytes()
            j += 1
    by_hand = b"".join(b"\x12" + small_varint(len(heads[5]) + len(x)) + heads[5] + bytes(x) for x in t)
    assert _messages(got)[5] == by_hand


def test_metadata_record_is_the_mcap_librarys():
    from mcap.records import Metadata, RecordBuilder
    data = {"a": "1", "bé": "x" * 300, "": "", "golfer/torso_k1": repr(3.898)}
    b = RecordBuilder()
    Metadata(name="parameters", metadata=data).write(b)
    assert metadata_record("parameters", data) == b.end()
    # a large one is built once per content: the same bytes, and a changed value is seen
    big = {f"golfer/k{i}": repr(i * 0.1) for i in range(300)}
    for _ in range(2):
        b = RecordBuilder()
        Metadata(name="parameters", metadata=big).write(b)
        assert metadata_record("parameters", big) == b.end()
        big["golfer/k7"] = "changed"


def test_schema_channel_and_chunk_index_records_are_the_mcap_librarys():
    """The records the writer builds by hand against ``mcap.records``' own writing of the same
    fields (non-ASCII text, empty strings and maps, large ids and offsets)."""
    from mcap.records import Channel, ChunkIndex, RecordBuilder, Schema

    def lib(rec) -> bytes:
        b = RecordBuilder()
        rec.write(b)
        return b.end()
    for data in (b"", bytes(range(256)) * 40):
        assert schema_record(7, "golfsim.golfer.Signals", "protobuf", data) == lib(
            Schema(id=7, name="golfsim.golfer.Signals", encoding="protobuf", data=data))
    for md in ({}, {"golfsim.fmi_names": '["a", "b\\u00e9"]', "é": "", "": "x" * 500}):
        assert channel_record(65535, 3, "/golfer/signals", "protobuf", md) == lib(
            Channel(id=65535, schema_id=3, topic="/golfer/signals", message_encoding="protobuf", metadata=md))
    for offs, comp in (({}, ""), ({1: 2**40 + 3, 65535: 17, 4: 0}, "lz4")):
        ci = ChunkIndex(message_start_time=2**62 + 5, message_end_time=2**63 - 1, chunk_start_offset=12345,
                        chunk_length=2**33, message_index_offsets=offs, message_index_length=99,
                        compression=comp, compressed_size=2**32 + 1, uncompressed_size=7)
        assert chunk_index_record(ci) == lib(ci)


def _log(path):
    with open(path, "rb") as f:
        r = make_reader(f, validate_crcs=True)
        msgs = [(ch.topic, m.log_time, m.publish_time, m.sequence, m.data)
                for _, ch, m in r.iter_messages(log_time_order=False)]
        s = r.get_summary()
        chans = sorted((c.topic, c.message_encoding, tuple(sorted(c.metadata.items()))) for c in s.channels.values())
        schemas = sorted((x.name, x.encoding, x.data) for x in s.schemas.values())
    with open(path, "rb") as f:
        md = [(m.name, m.metadata) for m in make_reader(f).iter_metadata()]
    return msgs, chans, schemas, md


@needs_kernel
def test_a_drives_log_is_the_same_with_the_python_references(tmp_path, monkeypatch):
    """The default drive logged twice in one session, with the compiled helpers and with the Python
    references (fixed log-time origin): every message (topic, log and publish time, sequence, data)
    the same, the same channels, schemas and metadata. The messages are compared as sorted lists:
    the chunks' boundaries depend on the wall clock (``max_unsaved_s``), and where a flush falls
    decides whether a component's last /tf entry is written with its instant or at the close
    (``tf_tail``), so the file order of that one message may differ between any two drives."""
    from golfsim.cosim.mcap_log import McapLogger
    from golfsim.cosim.observer import TimedObserver
    from golfsim.orchestration.drive import session as S
    from golfsim.orchestration.drive.mcap_scene import scene_writers, static_frames

    def create(path):
        lg = McapLogger(path, static_frames=static_frames(), writers=scene_writers(),
                        log_time_origin_ns=1_700_000_000_000_000_000)
        return S.DriveLog(lg, TimedObserver(lg))
    monkeypatch.setattr(S.DriveLog, "create", staticmethod(create))
    with S.DriveSession() as s:
        a = s.drive(log_path=tmp_path / "compiled.mcap")
        with monkeypatch.context() as m:
            m.setitem(native._loaded, "log", None)
            b = s.drive(log_path=tmp_path / "python.mcap")
    assert a.carry_m == b.carry_m
    la, lb = _log(tmp_path / "compiled.mcap"), _log(tmp_path / "python.mcap")
    assert len(la[0]) > 4000
    assert {t for t, *_ in la[0]} >= {"/tf", "/scene", "/golfer/signals", "/club/signals", "/ball_flight/signals"}
    assert sorted(la[0]) == sorted(lb[0])
    for x, y in zip(la[1:], lb[1:]):
        assert x == y


@pytest.mark.parametrize("max_points", [5, 500])
def test_trail_messages_packed_are_its_messages(max_points):
    """The trail's packed messages (joined once from their parts) are the messages it builds one
    by one (``_TrailState.message``), below and above ``max_points`` (subsampled there)."""
    from golfsim.cosim.foxglove_scene import _TrailState
    from golfsim.cosim.scene_items import Trail
    item = Trail("ball/trajectory", "ball_flight", ("r[1]", "r[2]", "r[3]"), radius=-2.0, max_points=max_points)
    st = _TrailState(item, [1, 2, 3], "world", 0.0)
    rng = np.random.default_rng(2)
    t = np.arange(12) * 0.05
    block = np.column_stack([t, rng.normal(size=(12, 3))])
    lt = 10**18 + np.rint(t * 1e9).astype(np.int64)
    got = []
    for a, b in ((0, 7), (7, 12)):               # two blocks: the points so far carry over
        lts, packed = st.encode(block[a:b], lt[a:b])
        assert list(lts) == lt[a:b].tolist()
        got += _messages(packed)
    w = st.point_dtype.itemsize
    recs = st.records(block[:, 1:])
    expect = [st.message(block[:i + 1, 1:], int(lt[i]), float(t[i]), recs[:(i + 1) * w]) for i in range(12)]
    assert got == expect


def test_another_library_in_the_helpers_place_is_not_called(tmp_path, monkeypatch, fmu_path):
    """The helpers are checked when loaded (their source's digest): another valid shared library in
    their place (an FMU's binary) is not called: a warning and the Python references; with
    GOLFSIM_STEP_KERNEL=c an error naming why."""
    import zipfile
    with zipfile.ZipFile(fmu_path("oscillator")) as z:
        other = z.read(next(n for n in z.namelist() if n.startswith("binaries/") and n.endswith(".so")))
    fake = tmp_path / "_log_kernel.so"
    fake.write_bytes(other)
    monkeypatch.setattr(native, "log_library_path", lambda: fake)
    monkeypatch.delitem(native._loaded, "log", raising=False)
    monkeypatch.setenv("GOLFSIM_STEP_KERNEL", "auto")
    with pytest.warns(RuntimeWarning, match="the logger's compiled helpers are not available"):
        assert native.log_kernel() is None
    monkeypatch.delitem(native._loaded, "log")
    monkeypatch.setenv("GOLFSIM_STEP_KERNEL", "c")
    with pytest.raises(native.KernelError, match="GOLFSIM_STEP_KERNEL=c: the logger's compiled helpers"):
        native.log_kernel()
    monkeypatch.delitem(native._loaded, "log", raising=False)


# ---- the Foxglove scene's and /tf's compiled paths (helper scene6) against their references ----

def _times_cases(rng):
    """Sample-time columns: a drive's grid, with repeats (an event), unsorted, NaN and inf."""
    grid = np.cumsum(np.full(400, 2e-4))
    rep = np.sort(np.concatenate([grid[:200], grid[50:60]]))
    shuffled = rng.permutation(grid[:100])
    odd = grid[:50].copy()
    odd[[3, 17]] = np.nan
    odd[30] = np.inf
    odd[31] = -np.inf
    return [grid, rep, shuffled, odd, grid[:1], grid[:0], rng.uniform(0, 1, 300)]


@needs_kernel
def test_select_is_the_references_rows_and_instant():
    """lk_select (the scene's and /tf's rate: the first sample at or after the next instant) gives the
    reference loop's rows and next instant, bit for bit, on grids, repeats, unsorted and NaN times,
    for eps 0 (the scene) and 1e-9 (/tf), from -inf and from a later instant, and on a strided column."""
    from golfsim.cosim.mcap_layout import _select_c, select_reference
    rng = np.random.default_rng(5)
    for t in _times_cases(rng):
        for nxt in (-np.inf, 0.0123, np.nan):
            for iv in (0.0, 1e-3, 0.05):
                for eps in (0.0, 1e-9):
                    rows, n_c = _select_c(lk, t, nxt, iv, eps)
                    ref, n_r = select_reference(t, nxt, iv, eps)
                    assert rows.tolist() == ref.tolist()
                    assert np.float64(n_c).tobytes() == np.float64(n_r).tobytes()
        block = np.column_stack([t, rng.normal(size=(len(t), 5))])      # column 0 of a block: strided
        assert _select_c(lk, block[:, 0], -np.inf, 1e-3, 1e-9)[0].tolist() == \
            select_reference(block[:, 0], -np.inf, 1e-3, 1e-9)[0].tolist()


def _scene_codec(rng_cols=False):
    """The golf scene's entity kinds in one component codec over a block of 1 + 35 columns."""
    from golfsim.cosim.foxglove_scene import FoxgloveSceneWriter, _ComponentCodec
    from golfsim.cosim.scene_items import Arrow, Body, LineStrip, Points, mat, vec
    names = [*vec("a"), *vec("b"), *mat("R"), *vec("o"), *vec("n"), *vec("p"), *vec("q"), *vec("s"), *vec("u")]
    cols = {n: j + 1 for j, n in enumerate(names)}
    w = FoxgloveSceneWriter.__new__(FoxgloveSceneWriter)
    w.frame_id = "world"
    items = [LineStrip("l", "c", (vec("a"), vec("b"))), Points("pts", "c", (vec("p"), vec("q"), vec("s")), radius=0.02),
             Body("body", "c", vec("u"), mat("R"), half_size=(0.1, 0.2, 0.3)),
             Arrow("arrow", "c", vec("o"), vec("n"), scale=0.15)]
    return _ComponentCodec([w._codec(it, cols) for it in items]), len(names) + 1


def _special_rows(rng, n, width):
    from scipy.spatial.transform import Rotation
    b = rng.normal(size=(n, width)) * 10.0 ** rng.integers(-3, 3, (n, width))
    b[:, 0] = np.cumsum(np.full(n, 2e-4))
    b[:, 7:16] = Rotation.random(n, random_state=1).as_matrix().reshape(n, 9)
    # the arrow's vector (columns 19-21): zero, along -x, near -x, tiny, NaN, inf
    b[0, 19:22] = 0.0
    b[1, 19:22] = (-1.0, 0.0, 0.0)
    b[2, 19:22] = (-1.0, 1e-12, 0.0)
    b[3, 19:22] = (1e-300, 0.0, 0.0)
    b[4, 19:22] = (np.nan, 1.0, 0.0)
    b[5, 19:22] = (np.inf, 0.0, 0.0)
    b[6, 7:16] = np.nan
    b[7, 7:16] = np.diag([1.0, -1, -1]).reshape(9)
    return b


@needs_kernel
def test_value_programs_are_the_numpy_references_doubles():
    """The entities' values by their compiled programs (lk_values) are the numpy lambdas' doubles bit
    for bit (line strips, spheres, a box's quaternion, an arrow's quaternion and lengths, with zero,
    -x, near -x, NaN and inf vectors and a NaN rotation), all rows and selected rows."""
    cc, width = _scene_codec()
    rng = np.random.default_rng(8)
    block = _special_rows(rng, 300, width)
    ref = cc.values(block)
    got = cc.program.run(block, lk=lk)
    assert got.view(np.uint64).tobytes() == ref.view(np.uint64).tobytes()
    rows = np.array([0, 1, 2, 3, 4, 5, 6, 7, 150, 299])
    assert cc.program.run(block, rows, lk=lk).view(np.uint64).tobytes() == \
        cc.values(block[rows]).view(np.uint64).tobytes()
    with pytest.raises(IndexError):
        cc.program.run(block[:, :10], lk=lk)


@needs_kernel
def test_compose_rows_is_the_references_scene_updates():
    """A component's SceneUpdates in one compiled call (values, timestamp and sim_time_s = repr of the
    time by the interpreter's float repr) are the Python path's messages (_scene_updates), for log
    times at 0, second boundaries, 2**42 ns and beyond, and for times whose repr is short, long,
    exponent-form or negative zero; with the texts made in Python too."""
    from golfsim.cosim.foxglove_scene import _scene_updates
    from golfsim.cosim.mcap_layout import REPR_TIMES
    cc, width = _scene_codec()
    rng = np.random.default_rng(9)
    block = _special_rows(rng, 40, width)
    block[:12, 0] = [0.0, -0.0, 1e-5, 1e16, 1.5e-7, 0.1, 123.0, 2e-4 * 3, np.nan, np.inf, 5e-324, 1e300]
    lt = np.array([0, 1, 999_999_999, 1_000_000_000, 1_000_000_001, 2**42 - 1, 2**42, 2**42 + 1,
                   1_700_000_000_123_456_789, 2**63 - 1] + list(range(5, 35)), dtype=np.int64)
    ref = _messages(_scene_updates(cc, block, lt))
    assert _messages(cc.composer.compose_rows(lk, cc.program, block, lt, None, REPR_TIMES)) == ref
    text = " ".join(map(repr, block[:, 0].tolist())).encode()
    assert _messages(cc.composer.compose_rows(lk, cc.program, block, lt, None, text)) == ref
    rows = np.array([1, 3, 8, 39])
    assert _messages(cc.composer.compose_rows(lk, cc.program, block, lt, rows, REPR_TIMES)) == \
        _messages(_scene_updates(cc, block[rows], lt[rows]))
    # without a program: the values given, heads from the log times (/tf's batches)
    vals = cc.values(block)
    assert _messages(cc.composer.compose_stamped(lt, vals)) == \
        _messages(cc.composer.compose(__import__("golfsim.cosim.mcap_layout", fromlist=["x"]).timestamp_fields(lt), vals))


@needs_kernel
def test_sim_time_repr_from_c_is_pythons_repr():
    """sim_time_s written by C through the interpreter's PyOS_double_to_string is Python's repr(t) on
    200 000 doubles of random bits and the special ones (the field's bytes, _metadata_field), and so
    are the texts it keeps by the doubles' bits (a second pass; a drive's grid and its neighbours)."""
    from golfsim.cosim.foxglove_scene import _metadata_field
    rng = np.random.default_rng(4)
    t = rng.integers(0, 2**63, 200_000, dtype=np.uint64).view(np.float64)
    t = np.concatenate([t, -t[:1000], [0.0, -0.0, np.nan, np.inf, -np.inf, 1e16, 1e15, 1e-4, 1e-5, 5e-324,
                                        np.finfo(float).max, 0.1 + 0.2, 2e-4 * 7]])
    t = t[np.isfinite(t) | np.isnan(t) | np.isinf(t)]
    out = np.empty(len(t) * 80, dtype=np.uint8)
    off = np.empty(len(t) + 1, dtype=np.int64)
    to_string, mem_free = lk.repr_fns
    assert to_string and mem_free
    expect = [_metadata_field(x) for x in t.tolist()]
    for _ in range(2):          # the second time mostly from the texts kept by the doubles' bits (and collisions)
        n = lk.sim_time_fields(len(t), t.ctypes.data, out.ctypes.data, len(out), off.ctypes.data, to_string, mem_free)
        data = out[:n].tobytes()
        got = [data[a:b] for a, b in zip(off[:-1].tolist(), off[1:].tolist())]
        assert got == expect
    # a sample time and its neighbours one ulp away (distinct bits, mostly distinct texts), twice
    g = np.cumsum(np.full(5000, 2e-4))
    near = np.concatenate([g, np.nextafter(g, 1.0), np.nextafter(g, 0.0), g])
    n = lk.sim_time_fields(len(near), near.ctypes.data, out.ctypes.data, len(out), off.ctypes.data, to_string, mem_free)
    data = out[:n].tobytes()
    o = off[:len(near) + 1].tolist()
    assert [data[a:b] for a, b in zip(o[:-1], o[1:])] == [_metadata_field(x) for x in near.tolist()]


@needs_kernel
@pytest.mark.parametrize("max_points", [5, 500])
@pytest.mark.parametrize("interval_s", [0.0, 0.05])
def test_trail_compiled_is_its_reference(max_points, interval_s):
    """The trail's compiled messages (lk_select_sorted, lk_trail) are encode_reference's, block by
    block (the points so far carried over), below and across max_points (the subsampled ones by
    message()), with a repeated time and, in one block, unsorted times (numpy's bisection followed)."""
    from golfsim.cosim.foxglove_scene import _TrailState
    from golfsim.cosim.scene_items import Trail
    item = Trail("ball/trajectory", "ball_flight", ("r[1]", "r[2]", "r[3]"), radius=-2.0, max_points=max_points)
    a, b = _TrailState(item, [1, 2, 3], "world", interval_s), _TrailState(item, [1, 2, 3], "world", interval_s)
    rng = np.random.default_rng(12)
    t = np.cumsum(rng.uniform(0.0, 0.04, 40))
    t[10] = t[9]
    block = np.column_stack([t, rng.normal(size=(40, 3))])
    lt = 10**18 + np.rint(t * 1e9).astype(np.int64)
    cuts = [(0, 3), (3, 4), (4, 20), (20, 40)]
    for lo, hi in cuts:
        la, pa = a.encode(block[lo:hi], lt[lo:hi], lk)
        lb, pb = b.encode_reference(block[lo:hi], lt[lo:hi])
        assert la.tolist() == lb.tolist()
        assert _messages(pa) == _messages(pb)
        assert (a.next_t, a.last, a.sent_last) == (b.next_t, b.last, b.sent_last)
    assert a.finish() == b.finish()
    shuffled = block[rng.permutation(40)]
    la, pa = a.encode(shuffled, lt, lk)
    lb, pb = b.encode_reference(shuffled, lt)
    assert la.tolist() == lb.tolist() and _messages(pa) == _messages(pb)


def _tf_logger():
    """A McapLogger's /tf state without a run: three components' frames (one without rotation, one of
    two frames) and a static frame."""
    from types import SimpleNamespace

    from golfsim.cosim.mcap_layout import StaticFrame, _FrameCodec
    from golfsim.cosim.mcap_log import McapLogger
    lg = McapLogger.__new__(McapLogger)
    lg._tf_composers, lg._tf_channel, lg.tf_interval_s = {}, 7, 1e-3
    st = StaticFrame("map", "world", (0.0, 0.0, 0.0), (0.7071067811865476, 0.0, 0.0, 0.7071067811865476))
    lg._static_tf = [_FrameCodec(st.parent, st.child).encode(np.array([st.translation]), np.array([st.quaternion]))]
    lg._comps = [SimpleNamespace(frames=[(_FrameCodec("world", "a"), [1, 2, 3], list(range(4, 13)))]),
                 SimpleNamespace(frames=[(_FrameCodec("world", "b"), [3, 2, 1], None),
                                         (_FrameCodec("b", "c"), [13, 14, 15], list(range(16, 25)))]),
                 SimpleNamespace(frames=[(_FrameCodec("world", "ball"), [1, 2, 3], None)])]
    return lg


@needs_kernel
def test_tf_values_and_uneven_instants_are_the_references():
    """/tf: the frames' values by their compiled program are _tf_values_reference's bit for bit; a
    batch whose components have different instants (the flight's ball beside the swing's last
    frames, the tails at the close, one component twice) composed by instant groups is the
    per-instant reference, message for message, in time order."""
    lg = _tf_logger()
    rng = np.random.default_rng(6)
    vals = _special_rows(rng, 60, 25)
    for c in lg._comps:
        got, ref = lg._tf_values(c, vals), lg._tf_values_reference(c, vals)
        assert got.view(np.uint64).tobytes() == ref.view(np.uint64).tobytes()
    base = 1_700_000_000 * 10**9
    lt_a = base + np.arange(0, 20) * 1_000_000
    lt_ball = base + np.concatenate([[0, 1_009_091], np.arange(2, 40) * 50_000_000])
    tf = [(lt_a, 0, lg._tf_values(lg._comps[0], vals[:20])), (lt_a[::2], 1, lg._tf_values(lg._comps[1], vals[:10])),
          (lt_ball, 2, lg._tf_values(lg._comps[2], vals[:40])),
          (lt_a[-1:] + 7, 0, lg._tf_values(lg._comps[0], vals[59:60])),
          (lt_a[3:4], 0, lg._tf_values(lg._comps[0], vals[50:51]))]       # component 0 twice at one instant
    chan, times, packed = lg._tf_stream(tf)
    chan_r, times_r, ref = lg._tf_stream_reference(tf)
    assert chan == chan_r and times.tolist() == times_r.tolist()
    assert _messages(packed) == ref
    # the same instants for all (the usual batch): the same as the composer's path and the reference
    even = [(lt_a, 0, tf[0][2]), (lt_a, 1, lg._tf_values(lg._comps[1], vals[:20]))]
    _, t_c, p_c = lg._tf_stream(even)
    assert t_c.tolist() == lt_a.tolist() and _messages(p_c) == lg._tf_stream_reference(even)[2]
    # an entry whose instants repeat (not increasing): the reference's messages
    rep = [(np.repeat(lt_a[:5], 2), 0, lg._tf_values(lg._comps[0], vals[:10])), (lt_a[:3], 2, tf[2][2][:3])]
    _, t_r, p_r = lg._tf_stream(rep)
    assert list(t_r) == lg._tf_stream_reference(rep)[1].tolist()
    assert (p_r if isinstance(p_r, list) else _messages(p_r)) == lg._tf_stream_reference(rep)[2]


@needs_kernel
@pytest.mark.parametrize("interval_s", [0.0, 1e-3])
def test_scene_batch_is_the_references_selection_and_updates(interval_s):
    """lk_scene_batch (the rows at the scene's rate and their SceneUpdates in one call) gives the
    reference loop's rows (their log times) and next instant and _scene_updates' messages of those rows, block by block
    (the instant carried over), with a repeated and a decreasing time."""
    from golfsim.cosim.foxglove_scene import _scene_updates
    from golfsim.cosim.mcap_layout import select_reference
    cc, width = _scene_codec()
    rng = np.random.default_rng(10)
    block = _special_rows(rng, 120, width)
    block[:, 0] = np.cumsum(rng.uniform(0, 6e-4, 120))
    block[40, 0] = block[39, 0]
    block[80, 0] = block[79, 0] - 1e-3
    lt = 1_700_000_000 * 10**9 + np.rint(block[:, 0] * 1e9).astype(np.int64)
    nxt_c = nxt_r = -np.inf
    for lo, hi in ((0, 1), (1, 50), (50, 50), (50, 120)):
        b, lb = block[lo:hi], lt[lo:hi]
        lts, nxt_c2, packed = cc.batch(lk, b, lb, nxt_c, interval_s)
        if interval_s > 0:
            ref_rows, nxt_r = select_reference(b[:, 0], nxt_r, interval_s)
            nxt_c = nxt_c2
            assert np.float64(nxt_c).tobytes() == np.float64(nxt_r).tobytes()
        else:
            ref_rows = np.arange(len(b))
        assert lts.tolist() == lb[ref_rows].tolist()
        assert _messages(packed) == (_messages(_scene_updates(cc, b[ref_rows], lb[ref_rows])) if len(ref_rows) else [])


@needs_kernel
def test_without_the_interpreters_repr_the_texts_are_made_in_python(monkeypatch):
    """Where the interpreter's float repr cannot be called from C (no ctypes.pythonapi, a build
    without the GIL: ``repr_fns`` = 0), the scene's and the trail's compiled messages take the texts
    made in Python: the same bytes as the references."""
    from golfsim.cosim.foxglove_scene import _scene_updates, _TrailState
    from golfsim.cosim.scene_items import Trail
    monkeypatch.setattr(lk, "repr_fns", (0, 0))
    cc, width = _scene_codec()
    rng = np.random.default_rng(13)
    block = _special_rows(rng, 30, width)
    lt = np.arange(30, dtype=np.int64) * 200_000 + 10**18
    rows = np.array([0, 4, 9, 29])
    assert _messages(cc.updates(lk, block, lt, rows)) == _messages(_scene_updates(cc, block[rows], lt[rows]))
    item = Trail("t", "c", ("r[1]", "r[2]", "r[3]"), max_points=20)
    a, b = _TrailState(item, [1, 2, 3], "world", 0.0), _TrailState(item, [1, 2, 3], "world", 0.0)
    assert _messages(a.encode(block[:, :4], lt, lk)[1]) == _messages(b.encode_reference(block[:, :4], lt)[1])
