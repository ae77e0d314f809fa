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
        assert lts == lt[a:b].tolist()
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
