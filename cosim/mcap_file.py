"""An MCAP file writer that takes messages in bulk, built on the public MCAP format.

The ``mcap`` library's ``Writer`` takes one message per call (a Python object, its statistics and
index entries per message: at a drive's ~8000 messages most of the logger's cost). This writer
builds a whole batch of Message records at once from arrays, following the MCAP specification
(https://mcap.dev/spec): a Message record is opcode 0x05, its length (uint64), then
``channel_id`` uint16, ``sequence`` uint32, ``log_time`` and ``publish_time`` uint64 and the data;
a Message Index record (0x07) per channel follows each Chunk, ``channel_id`` uint16 then an array
(uint32 byte length) of (``log_time`` uint64, ``offset`` uint64) pairs, offsets into the chunk's
uncompressed records; a Chunk record (0x06) is its header (the spec's fields, as the ``mcap`` library writes them)
and then the records as they are. Every other record (Header, Schema, Channel, Chunk Index, Metadata,
Attachment, Statistics, Summary Offset, Data End, Footer) is written with the ``mcap`` library's
public record classes (``mcap.records``), as its ``Writer`` writes them: schemas and channels in
the chunk where they are registered (so a file read front to back meets them before their
messages) and repeated in the summary, every index and the statistics, the summary CRC. Chunks
are uncompressed by default (``compression=""``, the spec's "none"), with the chunk record's CRC32
of its records (zlib-ng's SIMD CRC32 when installed: 0.4 ms for a drive's 6 MB, zlib's 1.6 ms); ``compression="lz4"`` compresses them (1.7:1 on a
drive's doubles, for 8-11 ms of CPU a drive: docs/performance.md) and keeps the integrity in the
LZ4 frame's content checksum (xxHash32, which every LZ4 frame decoder checks), the CRC32 left 0
("not computed"). Either way a damaged chunk is refused on reading
(tests/cosim/test_logs_kept.py::test_corrupt_chunk_is_reported_and_the_rest_before_it_kept). The readers that open the ``mcap`` Writer's files (the ``mcap``
tools, Foxglove, rerun; tests/drive/test_foxglove_log.py, tests/cosim/test_replay.py) open these.

The open chunk's records are one contiguous buffer: ``add_streams`` copies a batch's records into
it in log-time order by one gather (``lk_gather`` in cosim/log_kernel.c, given each record's head
and data as (address, length) segments of the streams' own buffers; its Python reference without
the compiled helpers), so no Python object is made per message. A chunk is written with one
``writev`` call to the stream (the Chunk's header, the records' buffer as it is, its Message
Indexes; a stream without ``writev`` gets one ``write``), and the stream's ``flush()`` is called
after it (``LogFile`` then knows the end of the last complete chunk).
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

import lz4.frame
import numpy as np
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    MetadataIndex,
    Opcode,
    RecordBuilder,
    Schema,
    Statistics,
    SummaryOffset,
)

from .native import log_kernel

try:            # CRC32 (the polynomial of zlib's and MCAP's) by zlib-ng's SIMD code: ~4x zlib's speed
    from zlib_ng.zlib_ng import crc32
except ImportError:          # pragma: no cover - zlib-ng is a dependency; the same checksum, slower
    from zlib import crc32

MCAP_MAGIC = b"\x89MCAP0\r\n"
#: a chunk's compression: "" (none, the default) or "lz4"
COMPRESSIONS = ("", "lz4")

#: a Message record's fixed part: opcode, record length, channel_id, sequence, log_time, publish_time
MESSAGE_HEAD = np.dtype([("op", "u1"), ("len", "<u8"), ("channel", "<u2"), ("seq", "<u4"),
                         ("log_time", "<u8"), ("publish_time", "<u8")])
_HEAD_SIZE = MESSAGE_HEAD.itemsize          # 31 bytes
_INDEX_ENTRY = np.dtype([("log_time", "<u8"), ("offset", "<u8")])


def _heads(channels: np.ndarray, log_times: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """The Message records' fixed parts for payloads of ``lengths`` bytes (publish time = log time,
    sequence 0)."""
    head = np.empty(len(lengths), dtype=MESSAGE_HEAD)
    head["op"] = Opcode.MESSAGE
    head["len"] = lengths + (_HEAD_SIZE - 9)          # the record's length after opcode and length
    head["channel"] = channels
    head["seq"] = 0
    head["log_time"] = log_times
    head["publish_time"] = log_times
    return head


def record_dtype(payload: np.dtype) -> np.dtype:
    """The dtype of whole Message records whose data is one ``payload`` (a fixed-layout message):
    ``head`` (filled by :meth:`BulkWriter.add_streams`), then ``data``. A caller that encodes its
    messages straight into an array of these hands them over without a copy of their bytes."""
    return np.dtype([("head", MESSAGE_HEAD), ("data", payload)])


@dataclass(frozen=True)
class Packed:
    """Messages one after the other in one buffer (a stream's payload for
    :meth:`BulkWriter.add_streams`): message i is ``data[starts[i]:starts[i] + lengths[i]]``."""

    data: object                 # bytes or a uint8 array
    starts: np.ndarray           # int64
    lengths: np.ndarray          # int64


class _Segments:
    """A batch's Message records as byte segments of source buffers, two per record (its head and
    its data; a whole record from a records array is one segment and an empty one)."""

    def __init__(self, sources: list):
        self.sources = list(sources)
        self._parts: list[tuple] = []

    def source(self, buf: np.ndarray) -> int:
        """Register a uint8 buffer (kept alive until the batch is copied); its number."""
        self.sources.append(np.ascontiguousarray(buf).view(np.uint8).reshape(-1))
        return len(self.sources) - 1

    def add(self, h_src: int, h_off, h_len, d_src: int, d_off, d_len) -> None:
        """The next records' segments: heads at h_off (h_len bytes) in source h_src, data at d_off
        (d_len bytes) in source d_src (arrays, or scalars for all)."""
        self._parts.append((h_src, d_src, h_off, h_len, d_off, d_len))   # scalars broadcast in arrays()

    def arrays(self, order: np.ndarray):
        """((sources, source of each segment, offset, address, length), record lengths), the records
        taken in ``order`` (segments 2i, 2i + 1: record i's head and data)."""
        bases = np.array([b.ctypes.data for b in self.sources], dtype=np.uint64)
        m = sum(len(p[2]) for p in self._parts)
        src = np.empty((m, 2), dtype=np.int64)
        off = np.empty((m, 2), dtype=np.int64)
        ln = np.empty((m, 2), dtype=np.int64)
        k = 0
        for h_src, d_src, h_off, h_len, d_off, d_len in self._parts:
            n = len(h_off)
            src[k:k + n, 0], src[k:k + n, 1] = h_src, d_src
            off[k:k + n, 0], off[k:k + n, 1] = h_off, d_off
            ln[k:k + n, 0], ln[k:k + n, 1] = h_len, d_len
            k += n
        src, off, ln = src[order], off[order], ln[order]
        rec = ln.sum(axis=1)
        src, off, ln = src.reshape(-1), off.reshape(-1), ln.reshape(-1)
        addr = bases[src] + off.astype(np.uint64)
        return (self.sources, src, off, addr, ln.astype(np.uint64)), rec


def _gather_reference(dst: np.ndarray, sources: list, src: np.ndarray, off: np.ndarray, ln: np.ndarray) -> int:
    """``lk_gather`` in Python: the segments' bytes one after the other into dst; the bytes copied."""
    views = [memoryview(sources[s])[o:o + n] for s, o, n in zip(src.tolist(), off.tolist(), ln.tolist())]
    data = b"".join(views)
    dst[:len(data)] = np.frombuffer(data, dtype=np.uint8)
    return len(data)


_METADATA: dict[tuple, bytes] = {}


def metadata_record(name: str, data: dict[str, str]) -> bytes:
    """A Metadata record (MCAP spec; the bytes ``mcap.records.Metadata`` writes, tested): opcode,
    length, ``name`` (u32-prefixed string), ``metadata`` (a u32 byte length, then each key and value
    u32-prefixed, in the dict's order). A large one (a run's parameters, ~300 entries) is built once
    per content (a session's drives write the same)."""
    if len(data) < 32:
        return _metadata_record(name, data)
    key = (name, *data.items())
    rec = _METADATA.get(key)
    if rec is None:
        if len(_METADATA) > 64:
            _METADATA.clear()
        rec = _METADATA[key] = _metadata_record(name, data)
    return rec


def _str(value: str) -> bytes:
    b = value.encode()
    return struct.pack("<I", len(b)) + b


def _str_map(data: dict[str, str]) -> bytes:
    """A map<string, string>: its u32 byte length, then each key and value u32-prefixed."""
    body = b"".join(_str(k) + _str(v) for k, v in data.items())
    return struct.pack("<I", len(body)) + body


def _metadata_record(name: str, data: dict[str, str]) -> bytes:
    body = _str(name) + _str_map(data)
    return struct.pack("<BQ", Opcode.METADATA, len(body)) + body


def schema_record(sid: int, name: str, encoding: str, data: bytes) -> bytes:
    """A Schema record (MCAP spec; the bytes ``mcap.records.Schema`` writes, tested): opcode,
    length, ``id`` u16, ``name`` and ``encoding`` (u32-prefixed strings), ``data`` (u32-prefixed)."""
    body = b"".join((struct.pack("<H", sid), _str(name), _str(encoding), struct.pack("<I", len(data)), data))
    return struct.pack("<BQ", Opcode.SCHEMA, len(body)) + body


def channel_record(cid: int, schema_id: int, topic: str, message_encoding: str, metadata: dict[str, str]) -> bytes:
    """A Channel record (MCAP spec; the bytes ``mcap.records.Channel`` writes, tested): opcode,
    length, ``id`` and ``schema_id`` u16, ``topic`` and ``message_encoding`` (u32-prefixed),
    ``metadata`` (a map)."""
    body = b"".join((struct.pack("<HH", cid, schema_id), _str(topic), _str(message_encoding), _str_map(metadata)))
    return struct.pack("<BQ", Opcode.CHANNEL, len(body)) + body


def chunk_index_record(c: ChunkIndex) -> bytes:
    """A Chunk Index record (MCAP spec; the bytes ``mcap.records.ChunkIndex`` writes, tested)."""
    offsets = b"".join(struct.pack("<HQ", k, v) for k, v in c.message_index_offsets.items())
    body = b"".join((struct.pack("<QQQQI", c.message_start_time, c.message_end_time, c.chunk_start_offset,
                                 c.chunk_length, len(offsets)), offsets, struct.pack("<Q", c.message_index_length),
                     _str(c.compression), struct.pack("<QQ", c.compressed_size, c.uncompressed_size)))
    return struct.pack("<BQ", Opcode.CHUNK_INDEX, len(body)) + body


class BulkWriter:
    """MCAP writer (see the module docstring). ``add_messages(channels, log_times, blobs)`` appends a
    batch to the open chunk in the order given; ``close_chunk()`` writes the chunk (also done when
    its uncompressed size passes ``chunk_size``); ``finish()`` writes the summary and the footer."""

    def __init__(self, stream, chunk_size: int = 4 * 1024 * 1024, compression: str = ""):
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression {compression!r}: one of {', '.join(map(repr, COMPRESSIONS))}")
        self.stream = stream
        self.chunk_size = int(chunk_size)
        self.compression = compression
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self._records: dict[tuple[int, int], bytes] = {}    # (opcode, id) -> a schema's or channel's record
        self.chunk_indexes: list[ChunkIndex] = []
        self.attachment_indexes: list[AttachmentIndex] = []
        self.metadata_indexes: list[MetadataIndex] = []
        self.stats = Statistics(attachment_count=0, channel_count=0, channel_message_counts={}, chunk_count=0,
                                message_count=0, message_end_time=0, message_start_time=0, metadata_count=0,
                                schema_count=0)
        self._buf = np.empty(self.chunk_size + (64 << 10), dtype=np.uint8)   # the open chunk's records
        self._size = 0
        self._index: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []   # (channels, log times, offsets)
        self._n_open = 0                      # messages in the open chunk
        self._started = False

    # -- records before the messages -----------------------------------------------------------
    def start(self, profile: str = "", library: str = "") -> None:
        b = RecordBuilder()
        Header(profile=profile, library=library).write(b)
        self._write(MCAP_MAGIC + b.end())
        self._started = True

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        sid = len(self.schemas) + 1
        self.schemas[sid] = Schema(id=sid, name=name, encoding=encoding, data=data)
        self.stats.schema_count += 1
        rec = self._records[(Opcode.SCHEMA, sid)] = schema_record(sid, name, encoding, data)
        self._put(rec)
        return sid

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict[str, str] | None = None) -> int:
        cid = len(self.channels) + 1
        md = dict(metadata or {})
        self.channels[cid] = Channel(id=cid, topic=topic, message_encoding=message_encoding, schema_id=schema_id,
                                     metadata=md)
        self.stats.channel_count += 1
        rec = self._records[(Opcode.CHANNEL, cid)] = channel_record(cid, schema_id, topic, message_encoding, md)
        self._put(rec)
        return cid

    def _reserve(self, n: int) -> None:
        """Room for n more bytes in the open chunk's buffer."""
        need = self._size + n
        if need > len(self._buf):
            buf = np.empty(max(need, 2 * len(self._buf)), dtype=np.uint8)
            buf[:self._size] = self._buf[:self._size]
            self._buf = buf

    def _put(self, data: bytes) -> None:
        self._reserve(len(data))
        self._buf[self._size:self._size + len(data)] = np.frombuffer(data, dtype=np.uint8)
        self._size += len(data)

    # -- messages ------------------------------------------------------------------------------
    def add_messages(self, channels: np.ndarray, log_times: np.ndarray, blobs: list[bytes]) -> None:
        """Message records for blobs[i] on channels[i] at log_times[i] (ns; publish time = log time,
        sequence 0), in this order, into the open chunk; a chunk is closed where the batch takes it
        past ``chunk_size`` (a chunk holds at least one message)."""
        n = len(blobs)
        if n == 0:
            return
        channels, log_times = np.asarray(channels, dtype=np.int64), np.asarray(log_times, dtype=np.int64)
        lengths = np.fromiter(map(len, blobs), dtype=np.int64, count=n)
        heads = np.frombuffer(_heads(channels, log_times, lengths).tobytes(), dtype=np.uint8)
        data = np.frombuffer(b"".join(blobs), dtype=np.uint8)
        seg = _Segments([heads, data])
        seg.add(0, np.arange(n, dtype=np.int64) * _HEAD_SIZE, _HEAD_SIZE, 1, np.cumsum(lengths) - lengths, lengths)
        self._append(channels, log_times, *seg.arrays(np.arange(n)))

    def add_streams(self, streams: list) -> int:
        """Several streams of messages, each in log-time order, merged by log time (ties in stream
        order) into the open chunk as ``add_messages`` adds them. A stream is ``(channel, log_times,
        payload)``: ``payload`` a list of bytes (one message each); or :class:`Packed` (the messages
        in one buffer); or ``(data, size)``: ``len(log_times)`` messages of ``size`` bytes each, one
        after the other in ``data``; or an array of ``record_dtype`` records, one per log time, whose
        data is filled in (their heads are filled here). The records are copied into the chunk in
        merged order by one gather (cosim/log_kernel.c ``lk_gather``; its Python reference without
        it), no Python object per message. Returns the number of messages added."""
        seg = _Segments([])
        lts, chans, counts = [], [], []
        for chan, lt, payload in streams:
            n = len(lt)
            if n == 0:
                continue
            lt = np.asarray(lt, dtype=np.int64)
            if isinstance(payload, np.ndarray):      # records (record_dtype): only their heads to fill
                w = payload.dtype.itemsize
                head = payload["head"][:n]
                head["op"], head["len"], head["channel"], head["seq"] = Opcode.MESSAGE, w - 9, chan, 0
                head["log_time"], head["publish_time"] = lt, lt
                src = seg.source(payload[:n].view(np.uint8))
                seg.add(src, np.arange(0, n * w, w, dtype=np.int64), w, src, 0, 0)
            else:
                if isinstance(payload, tuple):       # (data, size): n messages of size bytes
                    data, size = payload
                    lengths = np.full(n, size, dtype=np.int64)
                    starts = np.arange(0, n * size, size, dtype=np.int64)
                elif isinstance(payload, Packed):
                    data, starts, lengths = payload.data, payload.starts, payload.lengths
                else:                                # a list of bytes
                    lengths = np.fromiter(map(len, payload), dtype=np.int64, count=n)
                    starts = np.cumsum(lengths) - lengths
                    data = b"".join(payload)
                heads = seg.source(_heads(chan, lt, lengths).view(np.uint8))
                src = seg.source(np.frombuffer(data, dtype=np.uint8) if not isinstance(data, np.ndarray) else data)
                seg.add(heads, np.arange(0, n * _HEAD_SIZE, _HEAD_SIZE, dtype=np.int64), _HEAD_SIZE, src, starts,
                        lengths)
            lts.append(lt)
            chans.append(chan)
            counts.append(n)
        if not lts:
            return 0
        all_lt = np.concatenate(lts) if len(lts) > 1 else lts[0]
        # by log time, ties in stream order (a stable sort of the streams one after the other)
        order = np.argsort(all_lt, kind="stable")
        self._append(np.repeat(np.array(chans, dtype=np.int64), counts)[order], all_lt[order], *seg.arrays(order))
        return len(order)

    def _append(self, channels: np.ndarray, log_times: np.ndarray, seg: tuple, lengths: np.ndarray) -> None:
        """Whole Message records (``seg``: each one's two segments, head and data; ``lengths``: the
        records' sizes) into the open chunk, closing it where the batch takes it past ``chunk_size``
        (a chunk holds at least one message)."""
        n = len(lengths)
        lo = 0
        ends = np.cumsum(lengths)
        while lo < n:
            base = int(ends[lo - 1]) if lo else 0
            fit = int(np.searchsorted(ends[lo:], base + self.chunk_size - self._size, side="right"))
            if fit == 0 and self._n_open:
                self.close_chunk()
                continue
            hi = lo + max(fit, 1)
            self._add(channels[lo:hi], log_times[lo:hi], seg, lo, hi, lengths[lo:hi])
            if hi < n or self._size >= self.chunk_size:
                self.close_chunk()
            lo = hi

    def _add(self, channels: np.ndarray, log_times: np.ndarray, seg: tuple, lo: int, hi: int,
             lengths: np.ndarray) -> None:
        """Records lo..hi of ``seg`` copied to the end of the open chunk (their index entries kept)."""
        n = hi - lo
        ends = np.cumsum(lengths)
        total = int(ends[-1])
        offsets = self._size + ends - lengths
        self._reserve(total)
        sources, src, off, addr, seglen = seg
        dst = self._buf[self._size:self._size + total]
        a, ln = addr[2 * lo:2 * hi], seglen[2 * lo:2 * hi]
        lk = log_kernel()
        if lk is not None:
            got = lk.gather(dst.ctypes.data, len(a), a.ctypes.data, ln.ctypes.data)
        else:                                   # the reference: the segments' bytes joined
            got = _gather_reference(dst, sources, src[2 * lo:2 * hi], off[2 * lo:2 * hi], ln)
        if got != total:
            raise AssertionError(f"gathered {got} bytes of {total}")
        self._size += total
        self._index.append((np.asarray(channels, dtype=np.int64), np.asarray(log_times, dtype=np.int64), offsets))
        self._n_open += n
        st = self.stats
        lo_t, hi_t = int(np.min(log_times)), int(np.max(log_times))
        st.message_start_time = lo_t if st.message_count == 0 else min(st.message_start_time, lo_t)
        st.message_end_time = max(st.message_end_time, hi_t)
        st.message_count += n
        counts = np.bincount(channels)               # channel ids are small (1, 2, ...)
        cmc = st.channel_message_counts
        for c in np.flatnonzero(counts).tolist():
            cmc[c] = cmc.get(c, 0) + int(counts[c])

    @property
    def open_messages(self) -> int:
        return self._n_open

    def close_chunk(self) -> None:
        """Write the open chunk (compressed) and its message indexes, then ``stream.flush()``. A chunk
        without messages is kept open (its schema and channel records go with the next one)."""
        if self._n_open == 0:
            return
        size = self._size
        records = memoryview(self._buf[:size])      # written before the buffer is reused
        chans = np.concatenate([x[0] for x in self._index])
        lts = np.concatenate([x[1] for x in self._index])
        offs = np.concatenate([x[2] for x in self._index])
        if self.compression == "lz4":
            # integrity: the LZ4 frame's content checksum (xxHash32, checked by every LZ4 frame
            # decoder) in place of the chunk's CRC32 (0: "not computed", MCAP spec)
            body = lz4.frame.compress(records, content_checksum=True)
            crc = 0
        else:
            body, crc = records, crc32(records)     # the records as they are, one CRC32 call
        n_body = len(body)
        t0, t1 = int(lts.min()), int(lts.max())
        comp = self.compression.encode()
        # the Chunk record (MCAP spec; the bytes mcap.records.Chunk writes): opcode, length, message
        # start and end time, uncompressed size, CRC32, compression (u32-prefixed), records (u64-prefixed)
        head = (struct.pack("<BQQQQI", Opcode.CHUNK, 8 + 8 + 8 + 4 + 4 + len(comp) + 8 + n_body, t0, t1, size, crc)
                + struct.pack("<I", len(comp)) + comp + struct.pack("<Q", n_body))
        chunk_len = len(head) + n_body
        start = self.stream.tell()
        index_start = start + chunk_len
        out = [head, body]
        index_offsets = {}
        pos = index_start
        order = np.lexsort((lts, chans))               # by channel, then log time (stable)
        chans_o, lts_o, offs_o = chans[order], lts[order], offs[order]
        cuts = np.flatnonzero(np.diff(chans_o)) + 1
        entries = np.empty(len(order), dtype=_INDEX_ENTRY)          # every channel's, one after the other
        entries["log_time"], entries["offset"] = lts_o, offs_o
        allb = memoryview(entries.tobytes())
        es = _INDEX_ENTRY.itemsize
        for lo, hi in zip([0, *cuts.tolist()], [*cuts.tolist(), len(order)]):
            c = int(chans_o[lo])
            n_entries = (hi - lo) * es
            # Message Index: opcode, length, channel_id (u16), records (u32 byte length + entries)
            out += (struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 2 + 4 + n_entries, c, n_entries), allb[lo * es:hi * es])
            index_offsets[c] = pos
            pos += 15 + n_entries
        writev = getattr(self.stream, "writev", None)
        if writev is not None:
            writev(out)                        # one system call (LogFile)
        else:
            self._write(b"".join(out))
        self.chunk_indexes.append(ChunkIndex(
            message_start_time=t0, message_end_time=t1,
            chunk_start_offset=start, chunk_length=chunk_len, message_index_offsets=index_offsets,
            message_index_length=pos - index_start, compression=self.compression, compressed_size=n_body,
            uncompressed_size=size))
        self.stats.chunk_count += 1
        self._size, self._index, self._n_open = 0, [], 0
        self.stream.flush()

    # -- records outside the chunks ------------------------------------------------------------
    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        rec = metadata_record(name, data)
        self.metadata_indexes.append(MetadataIndex(offset=self.stream.tell(), length=len(rec), name=name))
        self.stats.metadata_count += 1
        self._write(rec)

    def add_attachment(self, create_time: int, log_time: int, name: str, media_type: str, data: bytes) -> None:
        b = RecordBuilder()
        Attachment(create_time=create_time, log_time=log_time, name=name, media_type=media_type, data=data).write(b)
        rec = b.end()
        self.attachment_indexes.append(AttachmentIndex(
            offset=self.stream.tell(), length=len(rec), log_time=log_time, create_time=create_time,
            data_size=len(data), name=name, media_type=media_type))
        self.stats.attachment_count += 1
        self._write(rec)

    def flush(self) -> None:
        """Close the open chunk; what was added is in the stream (``stream.flush()``)."""
        self.close_chunk()
        self.stream.flush()

    def finish(self) -> None:
        """The last chunk, Data End, the summary (schemas, channels, statistics, chunk, attachment and
        metadata indexes, summary offsets) and the footer with the summary CRC, then the magic."""
        self.close_chunk()
        b = RecordBuilder()
        DataEnd(data_section_crc=0).write(b)
        self._write(b.end())
        summary_start = self.stream.tell()
        sb = RecordBuilder()
        offsets = []

        def group(opcode, records) -> None:
            g0 = sb.count
            for r in records:
                if isinstance(r, bytes):         # a record written by hand (the same bytes)
                    sb.write(r)
                else:
                    r.write(sb)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + g0,
                                         group_length=sb.count - g0))

        group(Opcode.SCHEMA, [self._records[(Opcode.SCHEMA, i)] for i in self.schemas])
        group(Opcode.CHANNEL, [self._records[(Opcode.CHANNEL, i)] for i in self.channels])
        group(Opcode.STATISTICS, [self.stats])
        group(Opcode.CHUNK_INDEX, [chunk_index_record(c) for c in self.chunk_indexes])
        group(Opcode.ATTACHMENT_INDEX, self.attachment_indexes)
        group(Opcode.METADATA_INDEX, self.metadata_indexes)
        summary_offset_start = summary_start + sb.count
        for o in offsets:
            o.write(sb)
        summary = sb.end()
        crc = crc32(summary)
        crc = crc32(struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, summary_offset_start), crc)
        fb = RecordBuilder()
        Footer(summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=crc).write(fb)
        self._write(summary + fb.end() + MCAP_MAGIC)
        self.stream.flush()

    def _write(self, data: bytes) -> None:
        self.stream.write(data)


__all__ = ["BulkWriter", "MESSAGE_HEAD", "MCAP_MAGIC", "COMPRESSIONS", "Packed", "metadata_record", "schema_record",
           "channel_record", "chunk_index_record", "record_dtype"]
