"""Session files: an append-only msgpack record stream with an index, safe against a crash.

Layout (all integers little-endian)::

    magic   b"DXTREC1\\n"                      8 bytes
    record  u32 length | u32 crc32 | body     repeated; body = msgpack
    ...
    index   one record whose body is the index map
    trailer b"DXTIDX\\0\\0" | u64 index offset 16 bytes

The first record is the header map (``{"kind": "header", "rig", "created_t_ns", ...}``);
every other data record is a msgpack array ``[t_rx_ns, key, payload]``: the receive wall
time [ns], the key relative to ``teleop/<rig>/`` and the raw message bytes as they were on
the wire. The index map holds the byte offset and time of every data record.

A writer killed mid-write leaves at most one partial record and no trailer. The reader
then rebuilds the index by scanning, and stops at the first record whose length runs past
the end of the file or whose CRC does not match: everything written completely before the
crash replays.
"""

from __future__ import annotations

import os
import struct
import time
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO, NamedTuple

import msgpack

__all__ = [
    "MAGIC",
    "Record",
    "RecordingError",
    "SessionReader",
    "SessionWriter",
]

MAGIC = b"DXTREC1\n"
TRAILER_MAGIC = b"DXTIDX\0\0"
FORMAT_VERSION = 1
_REC_HEAD = struct.Struct("<II")  # length, crc32
_TRAILER = struct.Struct("<8sQ")
MAX_RECORD_BYTES = 64 * 1024 * 1024  # a length above this is corruption, not data


class RecordingError(ValueError):
    """A file is not a session recording, or cannot be written."""


class Record(NamedTuple):
    """One recorded message: receive time [ns since epoch], relative key, wire bytes."""

    t_ns: int
    key: str
    payload: bytes


class SessionWriter:
    """Appends records to a session file; :meth:`close` writes the index and trailer.

    Each record goes out in one ``write`` and the file is flushed every
    ``flush_period_s`` (and on close), so a crash loses at most that much data and never
    corrupts what was flushed before.
    """

    def __init__(self, path: str | Path, rig: str = "sim", flush_period_s: float = 0.2,
                 meta: dict[str, Any] | None = None) -> None:
        self.path = Path(path)
        try:
            self._f: BinaryIO = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise RecordingError(f"cannot write {self.path}: {exc.strerror}; check the "
                                 "directory exists and is writable") from None
        self._flush_period_s = flush_period_s
        self._last_flush_s = time.monotonic()
        self._offsets: list[int] = []
        self._times: list[int] = []
        self._key_counts: dict[str, int] = {}
        self._f.write(MAGIC)
        header = {"kind": "header", "version": FORMAT_VERSION, "rig": rig,
                  "created_t_ns": time.time_ns(), **(meta or {})}
        self._offset = len(MAGIC)
        self._append(msgpack.packb(header, use_bin_type=True))
        self._f.flush()  # a reader (or a crash) right away still finds a valid file
        self.closed = False

    def _append(self, body: bytes) -> int:
        offset = self._offset
        self._f.write(_REC_HEAD.pack(len(body), zlib.crc32(body)) + body)
        self._offset += _REC_HEAD.size + len(body)
        return offset

    def write(self, t_ns: int, key: str, payload: bytes) -> None:
        """Append one message received at ``t_ns`` [ns] on relative ``key``."""
        body = msgpack.packb([int(t_ns), key, bytes(payload)], use_bin_type=True)
        self._offsets.append(self._append(body))
        self._times.append(int(t_ns))
        self._key_counts[key] = self._key_counts.get(key, 0) + 1
        now = time.monotonic()
        if now - self._last_flush_s >= self._flush_period_s:
            self._f.flush()
            self._last_flush_s = now

    @property
    def count(self) -> int:
        """Messages written so far."""
        return len(self._offsets)

    def close(self) -> None:
        """Write the index record and the trailer, then close (idempotent)."""
        if self.closed:
            return
        index = {"kind": "index", "offsets": self._offsets, "t_ns": self._times,
                 "keys": self._key_counts}
        index_offset = self._append(msgpack.packb(index, use_bin_type=True))
        self._f.write(_TRAILER.pack(TRAILER_MAGIC, index_offset))
        self._f.flush()
        os.fsync(self._f.fileno())
        self._f.close()
        self.closed = True

    def __enter__(self) -> SessionWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass
class SessionReader:
    """Reads a session file; works on a file without index (a crashed writer) by scanning.

    Attributes:
        header: the header map (rig, created_t_ns, …).
        offsets: byte offset of every complete data record.
        times_ns: receive time of every data record [ns].
        indexed: True if the footer index was present and valid, False if rebuilt.
        truncated_bytes: bytes after the last complete record (0 for a clean file).
    """

    path: Path
    header: dict[str, Any] = field(default_factory=dict)
    offsets: list[int] = field(default_factory=list)
    times_ns: list[int] = field(default_factory=list)
    indexed: bool = False
    truncated_bytes: int = 0

    @classmethod
    def open(cls, path: str | Path) -> SessionReader:
        """Open and index ``path``.

        Raises:
            RecordingError: not a session file (wrong magic) or no readable header.
        """
        p = Path(path)
        try:
            data = p.read_bytes()
        except OSError as exc:
            raise RecordingError(f"cannot read {p}: {exc.strerror}") from None
        if not data.startswith(MAGIC):
            raise RecordingError(f"{p} is not a dexteleop session (no {MAGIC!r} magic); "
                                 "record one with `teleop record --out FILE`")
        reader = cls(path=p)
        reader._data = data
        head = _read_record(data, len(MAGIC))
        if head is None:
            raise RecordingError(f"{p}: the header record is incomplete or corrupt")
        header_body, first = head
        reader.header = msgpack.unpackb(header_body, raw=False)
        if not reader._load_index(data):
            reader._scan(data, first)
        return reader

    def _load_index(self, data: bytes) -> bool:
        if len(data) < len(MAGIC) + _TRAILER.size:
            return False
        magic, index_offset = _TRAILER.unpack_from(data, len(data) - _TRAILER.size)
        if magic != TRAILER_MAGIC or index_offset >= len(data) - _TRAILER.size:
            return False
        rec = _read_record(data, index_offset)
        if rec is None or rec[1] != len(data) - _TRAILER.size:
            return False
        try:
            index = msgpack.unpackb(rec[0], raw=False)
            offsets, times = list(index["offsets"]), list(index["t_ns"])
        except Exception:  # a corrupt index is rebuilt, not fatal
            return False
        if len(offsets) != len(times):
            return False
        self.offsets, self.times_ns, self.indexed = offsets, times, True
        return True

    def _scan(self, data: bytes, pos: int) -> None:
        end = len(data)
        while pos < end:
            rec = _read_record(data, pos)
            if rec is None:
                break
            body, nxt = rec
            try:
                obj = msgpack.unpackb(body, raw=False)
            except Exception:
                break
            if isinstance(obj, list) and len(obj) == 3:
                self.offsets.append(pos)
                self.times_ns.append(int(obj[0]))
            pos = nxt
        self.truncated_bytes = end - pos

    def __len__(self) -> int:
        return len(self.offsets)

    def record(self, i: int) -> Record:
        """The ``i``-th data record."""
        rec = _read_record(self._data, self.offsets[i])
        if rec is None:  # the index pointed at garbage: the file changed under us
            raise RecordingError(f"{self.path}: record {i} is corrupt")
        t_ns, key, payload = msgpack.unpackb(rec[0], raw=False)
        return Record(int(t_ns), key, payload)

    def __iter__(self) -> Iterator[Record]:
        for i in range(len(self.offsets)):
            yield self.record(i)

    def keys(self) -> dict[str, int]:
        """Message count per relative key."""
        counts: dict[str, int] = {}
        for rec in self:
            counts[rec.key] = counts.get(rec.key, 0) + 1
        return counts

    @property
    def duration_s(self) -> float:
        """Time from the first to the last record [s]."""
        if len(self.times_ns) < 2:
            return 0.0
        return (self.times_ns[-1] - self.times_ns[0]) * 1e-9


def _read_record(data: bytes, pos: int) -> tuple[bytes, int] | None:
    """``(body, next_offset)`` of the record at ``pos``, or None if partial or corrupt."""
    if pos + _REC_HEAD.size > len(data):
        return None
    length, crc = _REC_HEAD.unpack_from(data, pos)
    start = pos + _REC_HEAD.size
    if length > MAX_RECORD_BYTES or start + length > len(data):
        return None
    body = data[start:start + length]
    if zlib.crc32(body) != crc:
        return None
    return body, start + length
