"""Writing samples to MCAP: one channel per key with its JSON Schema, periodic flushes, rotation, counters.

`McapLogWriter` knows nothing about the bus: it is fed `RawSample`s (by the recorder worker, by tests) and decides
per key which channel, schema and encoding the sample gets:

* a key whose attachment names a known schema (or that the topic registry binds) gets a ``json`` channel with that
  schema's ``jsonschema`` record; a service mirror key gets the `ServiceEvent` schema with the service's request or
  reply schema inlined;
* a payload that does not decode as its key's type is counted ``undecodable`` and written, bytes unchanged, to a
  second, schemaless channel of the same key whose metadata says ``pushlab.undecodable = true``. The check is
  `codec.validate_structure`: every field's presence and type, with the base64 body of bulk ``bytes`` fields
  checked as a string but not decoded (decoding it would cost the recorder a third of its frame throughput), a
  long body by vectorised byte tests rather than by msgspec's scan of it;
* a key with no known type keeps its bytes in a schemaless channel whose message encoding is the transport's
  (``json`` for JSON, else the transport encoding string).

MCAP fields: ``log_time`` is the receive time (wall clock, ns; made non-decreasing so file order is log-time order),
``publish_time`` the header's sim-time stamp, ``sequence`` the header's sequence number (mod 2**32).

Durability: `flush` ends the open chunk and flushes the file; the recorder calls it at least once a second, so a
recorder killed with SIGKILL loses at most the last second, and `replay.reader` recovers every complete chunk.
"""

from __future__ import annotations

import io
import json
import logging
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from mcap.writer import CompressionType, IndexType, Writer

from bus import codec
from bus.base import RawSample, known_mirror_types
from bus.errors import DecodeError
from schemas.base import Message, mcap_schema_name
from schemas.meta import KeyCounts
from schemas.topics import TOPICS, Topic

log = logging.getLogger("pushlab.recorder")

MANIFEST_METADATA = "pushlab.manifest"
WORKER_METADATA_PREFIX = "pushlab.worker."
PROFILE = "pushlab"


@dataclass
class RotationPolicy:
    """When to start a new file: after ``max_bytes`` bytes or ``max_duration_s`` seconds, whichever comes first (a
    file may pass ``max_bytes`` by up to one chunk: its size is checked as chunks are written out)."""

    max_bytes: int | None = None
    max_duration_s: float | None = None


@dataclass
class _Channel:
    channel_id: int
    message_type: type[Message] | None


@dataclass
class _KeyState:
    counts: KeyCounts
    typed: _Channel | None = None
    raw: _Channel | None = None
    undecodable: _Channel | None = None
    last_seq: dict[str, int] = field(default_factory=dict)
    topic_type: type | None = None  # the key's declared topic type, resolved once (None: from each sample's meta)
    resolved: bool = False


class StreamedFile(io.FileIO):
    """A file written once, front to back, and not read back by its writer: what it has written leaves the page cache.

    Every `DROP_WINDOW_BYTES` written, it asks the kernel (``posix_fadvise(DONTNEED)``) to start writing out the
    dirty pages behind the last window and to drop the clean ones; the previous window, whose writeback was started
    one call earlier, is dropped then. A recording of gigabytes otherwise fills the page cache with pages the
    recorder never reads, each a fresh page to allocate and clear. Measured on this project's 2-core VM, 1500
    writes of 2 MiB to a new file, three runs each, alternating: 91, 332 and 631 writes/s with 15.6, 4.0 and 2.0 s
    of CPU as plain writes; 1683, 1726 and 1749 writes/s with 0.9 s of CPU each with this. Durability is
    unchanged or better (writeback starts sooner); `flush` and ``fsync`` mean what they mean for any file. Where
    the OS has no ``posix_fadvise`` it is a plain file.
    """

    DROP_WINDOW_BYTES = 32 * 2**20

    def __init__(self, path: str | Path) -> None:
        super().__init__(path, "w")
        self._written = 0
        self._advised_to = 0

    def write(self, data) -> int:
        written = super().write(data)
        self._written += written
        if self._written - self._advised_to >= self.DROP_WINDOW_BYTES and hasattr(os, "posix_fadvise"):
            os.posix_fadvise(self.fileno(), max(0, self._advised_to - self.DROP_WINDOW_BYTES), 0,
                             os.POSIX_FADV_DONTNEED)
            self._advised_to = self._written
        return written


def _mcap_encoding(transport_encoding: str) -> str:
    base = transport_encoding.split(";", 1)[0]
    return codec.MCAP_MESSAGE_ENCODING if base == codec.ENCODING_JSON else (transport_encoding or "application/octet-stream")


class McapLogWriter:
    """Writes a stream of samples to one MCAP file or a rotated series.

    Args:
        out: A ``.mcap`` path (rotations become ``<stem>_0001.mcap``, ...) or a directory (files
            ``rec_0000.mcap``, ``rec_0001.mcap``, ... inside it; a directory that already holds some, from a run
            that is resumed, gets the next numbers: nothing recorded is overwritten).
        rotation: When to rotate; never by default.
        compression: ``none`` (default), ``lz4`` or ``zstd``. Chunk CRCs are always written.
        chunk_size: Target uncompressed chunk size, bytes.
        validate: Check every typed payload's structure to count undecodable ones (the default). Without it,
            payloads are trusted and written to typed channels unchecked.
        manifest: The run manifest, written as MCAP metadata at the start of every file.
    """

    def __init__(self, out: str | Path, *, rotation: RotationPolicy | None = None, compression: str = "none",
                 chunk_size: int = 1024 * 1024, validate: bool = True, manifest: dict[str, str] | None = None) -> None:
        out = Path(out)
        if out.suffix == ".mcap":
            out.parent.mkdir(parents=True, exist_ok=True)
            self._directory, self._stem, self._first_name = out.parent, out.stem, out.name
        else:
            out.mkdir(parents=True, exist_ok=True)
            self._directory, self._stem, self._first_name = out, "rec", None
        taken = [int(p.stem.rsplit("_", 1)[1]) for p in self._directory.glob(f"{self._stem}_*.mcap")
                 if p.stem.rsplit("_", 1)[1].isdigit()]
        self._first_index = max(taken) + 1 if taken and self._first_name is None else 0
        self.rotation = rotation or RotationPolicy()
        self._compression = {"lz4": CompressionType.LZ4, "zstd": CompressionType.ZSTD,
                             "none": CompressionType.NONE}[compression]
        self._chunk_size = chunk_size
        self.validate = validate
        self.manifest = dict(manifest or {})
        self.worker_configs: dict[str, dict[str, str]] = {}
        self.schema_errors: dict[str, str] = {}
        self.keys: dict[str, _KeyState] = {}
        self.paths: list[Path] = []
        self.bytes_written_closed_files = 0
        self._last_log_time = 0
        self._writer: Writer | None = None
        self._stream = None
        self._opened_at = 0.0
        self._unsized_bytes = 0  # payload bytes written since the file's size was last checked for rotation
        self._open_next_file()

    # --- files ----------------------------------------------------------------------------------------------------
    @property
    def path(self) -> Path:
        """The file currently being written."""
        return self.paths[-1]

    @property
    def bytes_written(self) -> int:
        """Bytes on disk over all files of this run (the open file as of its last flush)."""
        return self.bytes_written_closed_files + (self._stream.tell() if self._stream else 0)

    def _open_next_file(self) -> None:
        index = self._first_index + len(self.paths)
        if index == 0 and self._first_name:
            name = self._first_name
        else:
            name = f"{self._stem}_{index:04d}.mcap"
        path = self._directory / name
        self._stream = io.BufferedWriter(StreamedFile(path))
        self._writer = Writer(self._stream, chunk_size=self._chunk_size, compression=self._compression,
                              index_types=IndexType.ALL)
        self._writer.start(profile=PROFILE, library="pushlab recorder")
        self.paths.append(path)
        self._opened_at = time.monotonic()
        self._schema_ids: dict[object, int] = {}
        for state in self.keys.values():
            state.typed = state.raw = state.undecodable = None
        self._writer.add_metadata(MANIFEST_METADATA, {**self.manifest, "file_index": str(index)})
        for name, data in self.worker_configs.items():
            self._writer.add_metadata(WORKER_METADATA_PREFIX + name, data)
        self._writer.flush()

    def _close_file(self) -> None:
        if self._writer is None:
            return
        self._writer.finish()
        self.bytes_written_closed_files += self._stream.tell()
        self._stream.close()
        self._writer = self._stream = None

    def _maybe_rotate(self, payload_bytes: int) -> None:
        # The file grows only when a chunk is written out (every ``chunk_size`` bytes of messages, or at a flush),
        # so its size is asked for only then: ``tell`` is a system call that gives up the GIL, and once per message
        # it handed the interpreter back and forth between this writer and the cell's threads it records.
        policy = self.rotation
        self._unsized_bytes += payload_bytes
        too_big = False
        if policy.max_bytes is not None and self._unsized_bytes >= self._chunk_size:
            self._unsized_bytes = 0
            too_big = self._stream.tell() >= policy.max_bytes
        too_old = policy.max_duration_s is not None and time.monotonic() - self._opened_at >= policy.max_duration_s
        if too_big or too_old:
            self._close_file()
            self._open_next_file()

    # --- metadata ---------------------------------------------------------------------------------------------------
    def add_worker_config(self, worker: str, data: dict[str, str]) -> None:
        """Adds a worker's config to the manifest (now, and at the start of every later file)."""
        self.worker_configs[worker] = data
        self._writer.add_metadata(WORKER_METADATA_PREFIX + worker, data)

    # --- channels -----------------------------------------------------------------------------------------------------
    def _schema_id(self, ident: object, name: str, document: bytes) -> int:
        schema_id = self._schema_ids.get(ident)
        if schema_id is None:
            schema_id = self._writer.register_schema(name=name, encoding=codec.MCAP_SCHEMA_ENCODING, data=document)
            self._schema_ids[ident] = schema_id
        return schema_id

    def _typed_channel(self, key: str, message_type: type[Message]) -> _Channel:
        mirror_types = known_mirror_types(key)
        if mirror_types is not None:
            schema_id = self._schema_id(mirror_types, message_type.schema_name,
                                        codec.service_event_schema(mirror_types))
        else:
            schema_id = self._schema_id(message_type, mcap_schema_name(message_type),
                                        codec.schema_document(message_type))
        channel_id = self._writer.register_channel(
            topic=key, message_encoding=codec.MCAP_MESSAGE_ENCODING, schema_id=schema_id,
            metadata={"pushlab.schema": message_type.schema_name, "pushlab.version": str(message_type.schema_version)})
        return _Channel(channel_id, message_type)

    def _raw_channel(self, key: str, encoding: str, undecodable: bool) -> _Channel:
        metadata = {"pushlab.transport_encoding": encoding}
        if undecodable:
            metadata["pushlab.undecodable"] = "true"
        message_encoding = encoding if undecodable else _mcap_encoding(encoding)
        channel_id = self._writer.register_channel(topic=key, message_encoding=message_encoding or "application/octet-stream",
                                                   schema_id=0, metadata=metadata)
        return _Channel(channel_id, None)

    @staticmethod
    def _type_for(state: _KeyState, sample: RawSample, meta: codec.Attachment | None) -> type[Message] | None:
        if not state.resolved:  # a key's declared topic does not change: the registry is asked once per key
            entry = TOPICS.resolve(sample.key)
            state.topic_type, state.resolved = (entry.type if isinstance(entry, Topic) else None), True
        return state.topic_type if state.topic_type is not None else codec.type_of(meta)

    def _channel_for(self, state: _KeyState, sample: RawSample, meta: codec.Attachment | None) -> tuple[_Channel, bool]:
        """The channel this sample goes to, and whether it decoded as its key's type."""
        message_type = None if sample.key in self.schema_errors else self._type_for(state, sample, meta)
        if message_type is None:
            if state.raw is None:
                state.raw = self._raw_channel(sample.key, sample.encoding, undecodable=False)
            return state.raw, True
        if self.validate:
            try:
                codec.validate_structure(sample.payload, message_type, sample.key)
            except DecodeError:
                state.counts.undecodable += 1
                if state.undecodable is None:
                    state.undecodable = self._raw_channel(sample.key, sample.encoding, undecodable=True)
                return state.undecodable, False
        if state.typed is None:
            try:
                state.typed = self._typed_channel(sample.key, message_type)
            except Exception as error:  # a schema that cannot be described must not cost the data
                log.exception("no schema for %s (%s); recording the key raw", sample.key, message_type.schema_name)
                self.schema_errors[sample.key] = repr(error)
                return self._channel_for(state, sample, meta)
        return state.typed, True

    # --- writing ------------------------------------------------------------------------------------------------------
    def write(self, sample: RawSample) -> bool:
        """Writes one sample; returns False when its payload did not decode as its key's type (kept raw)."""
        meta = sample.meta
        key, payload = sample.key, sample.payload
        state = self.keys.get(key)
        if state is None:
            state = self.keys[key] = _KeyState(KeyCounts(key=key))
        counts = state.counts
        counts.received += 1
        counts.bytes += len(payload)
        if meta is not None:
            previous = state.last_seq.get(meta.source)
            if previous is not None and meta.seq > previous + 1:
                counts.lost += meta.seq - previous - 1
            state.last_seq[meta.source] = meta.seq

        channel, decodable = self._channel_for(state, sample, meta)
        log_time = sample.received_ns
        if log_time < self._last_log_time:
            log_time = self._last_log_time
        self._last_log_time = log_time
        if meta is None:
            publish_time, sequence = log_time, 0
        else:
            publish_time, sequence = (meta.stamp_ns if meta.stamp_ns >= 0 else log_time), meta.seq & 0xFFFFFFFF
        self._writer.add_message(channel.channel_id, log_time=log_time, data=payload, publish_time=publish_time,
                                 sequence=sequence)
        counts.written += 1
        if self.rotation.max_bytes is not None or self.rotation.max_duration_s is not None:
            self._maybe_rotate(len(payload))
        return decodable

    def flush(self) -> None:
        """Ends the open chunk and flushes it to the OS: everything written so far survives a SIGKILL."""
        if self._writer is not None:
            self._writer.flush()
            self._unsized_bytes = self._chunk_size  # a chunk was written out: the next write checks the size

    def counts(self) -> list[KeyCounts]:
        """Per-key counters, sorted by key."""
        return [self.keys[k].counts for k in sorted(self.keys)]

    def close(self) -> None:
        """Finalises the current file (summary, indexes, footer); idempotent."""
        self._close_file()


def manifest_from(values: dict[str, object]) -> dict[str, str]:
    """MCAP metadata values must be strings: JSON-encodes the non-string ones."""
    return {k: v if isinstance(v, str) else json.dumps(v, sort_keys=True) for k, v in values.items()}


def host_name() -> str:
    """This machine's host name."""
    return os.uname().nodename
