"""Reading recorded runs: one MCAP file or a directory of rotated files, with recovery of truncated files.

Files are read as a stream of records (never through the summary section), so a file whose writer was killed (no
footer, a torn last chunk) yields every complete chunk before the cut, and a chunk that fails its CRC is skipped
while the chunks after it are still read; the damage is reported per file in `LogReader.reports` instead of
raised. Messages come in file order, which the recorder keeps equal to log-time
order; rotated files are read in name order.

Filters: key expressions (``pushlab/cell0/sensors/**``), a publish-time (sim-time) window, and an episode id (the
window between that episode's ``start`` and ``end`` `EpisodeEvent`, in the episode's cell).
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import msgspec
from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Message as McapMessage, Metadata
from mcap.stream_reader import StreamReader, breakup_chunk

from bus import codec
from bus.keys import key_matches
from schemas.base import SCHEMAS, Header, Message
from schemas.meta import EpisodeEvent
from schemas.topics import EPISODE, split_key


# What a damaged file raises while being read: a torn record, a bad CRC, a chunk that does not decompress.
_DAMAGE = (McapError, EOFError, struct.error, ValueError, KeyError, zlib.error, RuntimeError)


def _describe(error: Exception) -> str:
    return f"{type(error).__name__}: {error}" if str(error) else f"{type(error).__name__} (file cut short)"


class LogError(Exception):
    """A log cannot be read at all (missing path, no MCAP file, not MCAP)."""


@dataclass(frozen=True)
class LoggedMessage:
    """One recorded message.

    Attributes:
        key: The Zenoh key (MCAP channel topic).
        log_time_ns: Receive time, wall clock, ns since the Unix epoch.
        publish_time_ns: The header's sim-time stamp, ns.
        sequence: The header's sequence number (mod 2**32).
        data: The payload bytes, exactly as received.
        encoding: The MCAP message encoding (``json`` for typed channels).
        schema_name: The pushlab schema name, empty for raw channels.
        schema_version: The pushlab schema version, 0 for raw channels.
        undecodable: The recorder kept this payload raw because it did not decode as its key's type.
        transport_encoding: The transport's encoding string for raw channels.
    """

    key: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes
    encoding: str
    schema_name: str = ""
    schema_version: int = 0
    undecodable: bool = False
    transport_encoding: str = ""

    @property
    def message_type(self) -> type[Message] | None:
        """The registered type of a typed channel's messages, when this process knows it."""
        return SCHEMAS.get(self.schema_name, self.schema_version) if self.schema_name else None

    def decode(self) -> Message:
        """The payload as its typed message; raises `LogError` for raw channels and unknown schemas."""
        message_type = self.message_type
        if message_type is None or self.undecodable:
            raise LogError(f"{self.key}: no known schema to decode with ({self.schema_name or 'raw channel'})")
        return codec.decode(self.data, message_type, self.key)

    def attachment(self) -> bytes | None:
        """The bus attachment this message was published with, rebuilt for replay (None for raw channels)."""
        if not self.schema_name or self.undecodable:
            return None
        source = _header_source(self.data)
        return codec.encode_attachment(codec.Attachment(self.schema_name, self.schema_version, self.publish_time_ns,
                                                        self.sequence, source))


class _HeaderOnly(msgspec.Struct):
    header: Header = msgspec.field(default_factory=Header)


_header_decoder = msgspec.json.Decoder(_HeaderOnly)


def _header_source(data: bytes) -> str:
    try:
        return _header_decoder.decode(data).header.source
    except (msgspec.DecodeError, msgspec.ValidationError):
        return ""


@dataclass
class FileReport:
    """How reading one file went.

    Attributes:
        path: The file.
        messages: Messages read from it (before filters).
        complete: The file was read to its end with no damage (its writer finished cleanly).
        damage: What was wrong, for a truncated or corrupt file; empty otherwise.
        skipped_chunks: Chunks that failed their CRC or did not decompress (their messages are lost, the rest kept).
    """

    path: Path
    messages: int = 0
    complete: bool = False
    damage: str = ""
    skipped_chunks: int = 0


def list_log_files(path: str | Path | list[Path]) -> list[Path]:
    """The MCAP files of a log: the file itself, the ``*.mcap`` files of a directory (recursively) in name order, or
    the given list of files."""
    if isinstance(path, list):
        return [Path(p) for p in path]
    path = Path(path)
    if path.is_file():
        return [path]
    if path.is_dir():
        files = sorted(p for p in path.rglob("*.mcap") if p.is_file())
        if files:
            return files
        raise LogError(f"no .mcap files under {path}")
    raise LogError(f"no such log: {path}")


class LogReader:
    """Iterates the messages of a recorded run.

    Args:
        path: An ``.mcap`` file or a directory of them (rotated files of one run).
        keys: Key expressions to keep (``*`` one chunk, ``**`` any); all keys when None.
        start_ns: Keep messages with ``publish_time_ns >= start_ns``.
        end_ns: Keep messages with ``publish_time_ns <= end_ns``.
        episode: Keep messages inside this episode's start/end window (in its cell).
    """

    def __init__(self, path: str | Path | list[Path], *, keys: list[str] | None = None, start_ns: int | None = None,
                 end_ns: int | None = None, episode: str | None = None) -> None:
        self.files = list_log_files(path)
        self.keys = keys
        self.start_ns = start_ns
        self.end_ns = end_ns
        self.episode = episode
        self.reports: list[FileReport] = []
        self.metadata: dict[str, dict[str, str]] = {}

    # --- raw records -------------------------------------------------------------------------------------------------
    def _iter_file(self, path: Path, report: FileReport) -> Iterator[LoggedMessage]:
        channels: dict[int, Channel] = {}
        with open(path, "rb") as stream:
            reader = StreamReader(stream, emit_chunks=True)
            try:
                for record in reader.records:
                    if isinstance(record, Chunk):
                        try:
                            inner = breakup_chunk(record, validate_crc=True)
                        except _DAMAGE as error:  # a corrupt chunk costs its own messages only
                            report.skipped_chunks += 1
                            report.damage = f"skipped corrupt chunk(s): {type(error).__name__}: {error}"
                            continue
                    else:
                        inner = [record]
                    for item in inner:
                        if isinstance(item, McapMessage):
                            channel = channels.get(item.channel_id)
                            if channel is None:
                                continue  # its channel record was in a corrupt chunk
                            report.messages += 1
                            yield self._logged(channel, item)
                        elif isinstance(item, Channel):
                            channels[item.id] = item
                        elif isinstance(item, Metadata):
                            self.metadata.setdefault(item.name, {}).update(item.metadata)
                report.complete = not report.skipped_chunks
            except _DAMAGE as error:
                report.damage = "; ".join(filter(None, [report.damage, _describe(error)]))

    @staticmethod
    def _logged(channel: Channel, record: McapMessage) -> LoggedMessage:
        meta = channel.metadata
        return LoggedMessage(
            key=channel.topic, log_time_ns=record.log_time, publish_time_ns=record.publish_time,
            sequence=record.sequence, data=record.data, encoding=channel.message_encoding,
            schema_name=meta.get("pushlab.schema", ""), schema_version=int(meta.get("pushlab.version", "0") or 0),
            undecodable=meta.get("pushlab.undecodable") == "true",
            transport_encoding=meta.get("pushlab.transport_encoding", ""))

    def iter_raw(self) -> Iterator[LoggedMessage]:
        """Every message of every file that passes the filters, undecoded, in file order."""
        self.reports = []
        windows = self._episode_windows() if self.episode is not None else None
        for path in self.files:
            report = FileReport(path)
            self.reports.append(report)
            for message in self._iter_file(path, report):
                if self._keep(message, windows):
                    yield message

    def iter_messages(self) -> Iterator[tuple[LoggedMessage, Message | None]]:
        """Like `iter_raw`, with each typed message decoded (None for raw channels and unknown schemas)."""
        for logged in self.iter_raw():
            decoded = None
            if logged.message_type is not None and not logged.undecodable:
                decoded = logged.decode()
            yield logged, decoded

    def _keep(self, message: LoggedMessage, windows: dict[str, tuple[int, int]] | None) -> bool:
        if self.keys is not None and not any(key_matches(expr, message.key) for expr in self.keys):
            return False
        if self.start_ns is not None and message.publish_time_ns < self.start_ns:
            return False
        if self.end_ns is not None and message.publish_time_ns > self.end_ns:
            return False
        if windows is not None:
            parts = split_key(message.key)
            window = windows.get(parts[0]) if parts else None
            if window is None or not window[0] <= message.publish_time_ns <= window[1]:
                return False
        return True

    def _episode_windows(self) -> dict[str, tuple[int, int]]:
        """{cell: (start_ns, end_ns)} of the selected episode, from its EpisodeEvents."""
        windows: dict[str, list[int]] = {}
        for path in self.files:
            for message in self._iter_file(path, FileReport(path)):
                parts = split_key(message.key)
                if parts is None or f"{parts[1]}/{parts[2]}" != EPISODE.path or message.undecodable:
                    continue
                event = codec.decode(message.data, EpisodeEvent, message.key)
                if event.episode_id != self.episode:
                    continue
                window = windows.setdefault(parts[0], [event.header.stamp_ns, 2**63 - 1])
                if event.event == "start":
                    window[0] = event.header.stamp_ns
                elif event.event == "end":
                    window[1] = event.header.stamp_ns
        if not windows:
            raise LogError(f"episode {self.episode!r} is not in {', '.join(map(str, self.files))}")
        return {cell: (w[0], w[1]) for cell, w in windows.items()}


@dataclass
class KeySummary:
    """What one key holds in a log."""

    key: str
    schema: str
    count: int = 0
    bytes: int = 0
    undecodable: int = 0
    first_publish_ns: int = 0
    last_publish_ns: int = 0


@dataclass
class LogSummary:
    """A whole log at a glance: what `pushlab info` prints."""

    files: list[FileReport]
    keys: dict[str, KeySummary] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    messages: int = 0
    first_log_ns: int = 0
    last_log_ns: int = 0

    @property
    def recovered(self) -> bool:
        """Some file was cut short (its writer died); what is listed is what was recovered."""
        return any(not f.complete for f in self.files)


def summarize(path: str | Path) -> LogSummary:
    """Per-key counts, schemas, time spans, the manifest and per-file damage of a log."""
    reader = LogReader(path)
    keys: dict[str, KeySummary] = {}
    summary = LogSummary(files=[])
    for message in reader.iter_raw():
        entry = keys.get(message.key)
        if entry is None:
            schema = message.schema_name or f"raw ({message.transport_encoding or message.encoding})"
            entry = keys[message.key] = KeySummary(message.key, schema, first_publish_ns=message.publish_time_ns)
        entry.count += 1
        entry.bytes += len(message.data)
        entry.undecodable += message.undecodable
        entry.first_publish_ns = min(entry.first_publish_ns, message.publish_time_ns)
        entry.last_publish_ns = max(entry.last_publish_ns, message.publish_time_ns)
        if summary.messages == 0:
            summary.first_log_ns = message.log_time_ns
        summary.last_log_ns = max(summary.last_log_ns, message.log_time_ns)
        summary.messages += 1
    summary.files = reader.reports
    summary.keys = dict(sorted(keys.items()))
    summary.metadata = reader.metadata
    return summary
