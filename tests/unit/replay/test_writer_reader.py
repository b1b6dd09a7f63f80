"""Writing and reading MCAP: bytes and order kept, raw and undecodable payloads kept, rotation, recovery."""

from __future__ import annotations

import json

import jsonschema
import pytest
from mcap.reader import make_reader

from bus.base import RawSample
from replay.reader import LogError, LogReader, summarize
from replay.writer import MANIFEST_METADATA, McapLogWriter, RotationPolicy
from schemas.meta import ServiceEvent
from tests.unit.replay.helpers import record_session


def test_every_sample_comes_back_identical_and_in_order(tmp_path):
    writer = McapLogWriter(tmp_path / "log.mcap", manifest={"git_commit": "abc"})
    samples = record_session(writer)
    writer.close()
    logged = list(LogReader(tmp_path / "log.mcap").iter_raw())
    assert [(m.key, m.data) for m in logged] == [(s.key, s.payload) for s in samples]
    for message, sample in zip(logged, samples):
        meta = sample.meta
        if meta is not None:
            assert message.publish_time_ns == meta.stamp_ns and message.sequence == meta.seq
    counts = {c.key: c for c in writer.counts()}
    assert all(c.received == c.written for c in counts.values())
    assert sum(c.written for c in counts.values()) == len(samples)


def test_standard_tools_decode_the_log_without_pushlab(tmp_path):
    """mcap's own indexed reader, json and jsonschema only: every typed message validates against its schema."""
    writer = McapLogWriter(tmp_path / "log.mcap", manifest={"git_commit": "abc"})
    record_session(writer)
    writer.close()
    with open(tmp_path / "log.mcap", "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary.statistics.message_count > 0
        validated = raw = 0
        for schema, channel, message in reader.iter_messages():
            if schema is None:
                raw += 1
                assert channel.topic == "pushlab/c/raw/blob" and channel.message_encoding == "text/plain"
                continue
            assert (schema.encoding, channel.message_encoding) == ("jsonschema", "json")
            jsonschema.validate(json.loads(message.data), json.loads(schema.data))
            validated += 1
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert validated > 0 and raw == 20
    assert metadata[MANIFEST_METADATA]["git_commit"] == "abc"


def test_query_traffic_is_recorded_with_the_exact_request_and_reply(tmp_path):
    writer = McapLogWriter(tmp_path / "log.mcap")
    samples = record_session(writer)
    writer.close()
    events = [(m, m.decode()) for m in LogReader(tmp_path / "log.mcap", keys=["pushlab/c/demo/echo/*"]).iter_raw()]
    assert len(events) == 8  # 4 queries, a request and a reply each
    requests = [e for m, e in events if e.kind == "request"]
    assert [json.loads(bytes(r.payload))["text"] for r in requests] == ["q0", "q5", "q10", "q15"]
    assert all(isinstance(e, ServiceEvent) for _, e in events)
    assert len({m.key for m, _ in events}) == 2
    assert len(samples) > 0


def test_untyped_and_undecodable_payloads_are_kept_raw(tmp_path):
    writer = McapLogWriter(tmp_path / "log.mcap")
    writer.write(RawSample("pushlab/c/sim/clock", b'{"header": {"seq": "x"}}', "application/json", None, 1))
    writer.write(RawSample("pushlab/c/sim/clock", b'{"tick": 3}', "application/json", None, 2))
    writer.write(RawSample("pushlab/c/unknown/thing", b"\x00\x01", "zenoh/bytes", None, 3))
    writer.write(RawSample("elsewhere/key", b"{}", "application/json", None, 4))
    writer.close()
    counts = {c.key: c for c in writer.counts()}
    assert counts["pushlab/c/sim/clock"].undecodable == 1 and counts["pushlab/c/sim/clock"].written == 2
    logged = list(LogReader(tmp_path / "log.mcap").iter_raw())
    assert [m.data for m in logged] == [b'{"header": {"seq": "x"}}', b'{"tick": 3}', b"\x00\x01", b"{}"]
    assert [m.undecodable for m in logged] == [True, False, False, False]
    assert logged[0].schema_name == "" and logged[1].schema_name == "pushlab.meta.Clock"
    assert logged[2].encoding == "zenoh/bytes" and logged[3].encoding == "json"
    with pytest.raises(LogError):
        logged[0].decode()


def test_gaps_in_sequence_numbers_count_as_lost(tmp_path):
    from bus import codec

    writer = McapLogWriter(tmp_path / "log.mcap")
    for seq in (1, 2, 5, 6, 9):
        attachment = codec.encode_attachment(codec.Attachment("pushlab.meta.Clock", 1, seq, seq, "sim"))
        writer.write(RawSample("pushlab/c/sim/clock", b"{}", "application/json", attachment, seq))
    writer.close()
    assert writer.counts()[0].lost == 4


def test_rotation_by_size_splits_into_files_read_back_in_order(tmp_path):
    writer = McapLogWriter(tmp_path / "run", rotation=RotationPolicy(max_bytes=4096), chunk_size=1024)
    samples = record_session(writer, ticks=60)
    writer.close()
    assert len(writer.paths) > 3
    assert [p.name for p in writer.paths[:2]] == ["rec_0000.mcap", "rec_0001.mcap"]
    logged = list(LogReader(tmp_path / "run").iter_raw())
    assert [m.data for m in logged] == [s.payload for s in samples]
    summary = summarize(tmp_path / "run")
    assert all(f.complete for f in summary.files)
    assert all(MANIFEST_METADATA in summary.metadata for _ in [0])


def test_a_resumed_run_adds_files_after_the_existing_ones_and_overwrites_nothing(tmp_path):
    first = McapLogWriter(tmp_path / "run", rotation=RotationPolicy(max_bytes=4096), chunk_size=1024)
    before = record_session(first, ticks=30)
    first.close()
    kept = {p.name: p.read_bytes() for p in first.paths}
    second = McapLogWriter(tmp_path / "run")
    after = record_session(second, ticks=10, cell="d")
    second.close()
    assert second.paths[0].name == f"rec_{len(first.paths):04d}.mcap"
    assert {p.name: p.read_bytes() for p in first.paths} == kept
    assert [m.data for m in LogReader(tmp_path / "run").iter_raw()] == [s.payload for s in before + after]


def test_rotation_by_duration(tmp_path):
    writer = McapLogWriter(tmp_path / "run", rotation=RotationPolicy(max_duration_s=0.0))
    samples = record_session(writer, ticks=3)
    writer.close()
    assert len(writer.paths) == len(samples) + 1  # a new file after every message
    assert [m.data for m in LogReader(tmp_path / "run").iter_raw()] == [s.payload for s in samples]


def test_a_file_cut_anywhere_yields_every_complete_chunk_and_reports_damage(tmp_path):
    path = tmp_path / "log.mcap"
    writer = McapLogWriter(path, chunk_size=2048)
    samples = record_session(writer, ticks=40)
    writer.flush()  # what a killed recorder leaves: flushed chunks, no summary, no footer
    data = path.read_bytes()
    flushed = writer.bytes_written
    writer.close()
    full = [m.data for m in LogReader(path).iter_raw()]
    assert full == [s.payload for s in samples]
    previous = -1
    for cut in range(64, len(data), max(1, len(data) // 97)):
        (tmp_path / "cut.mcap").write_bytes(data[:cut])
        reader = LogReader(tmp_path / "cut.mcap")
        recovered = [m.data for m in reader.iter_raw()]
        assert recovered == full[: len(recovered)], f"cut at {cut}: recovered messages are not a prefix"
        assert len(recovered) >= previous
        previous = len(recovered)
        assert not reader.reports[0].complete and reader.reports[0].damage
    (tmp_path / "flushed.mcap").write_bytes(data[:flushed])
    assert [m.data for m in LogReader(tmp_path / "flushed.mcap").iter_raw()] == full


def test_a_corrupt_chunk_costs_only_its_own_messages(tmp_path):
    path = tmp_path / "log.mcap"
    writer = McapLogWriter(path, chunk_size=2048)
    samples = record_session(writer, ticks=40)
    writer.close()
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    data[middle:middle + 8] = b"\x00CORRUPT"
    (tmp_path / "bad.mcap").write_bytes(bytes(data))
    reader = LogReader(tmp_path / "bad.mcap")
    recovered = [m.data for m in reader.iter_raw()]
    report = reader.reports[0]
    assert report.skipped_chunks == 1 and "corrupt chunk" in report.damage and not report.complete
    everything = [s.payload for s in samples]
    assert 0 < len(recovered) < len(everything)
    assert recovered[-1] == everything[-1]  # chunks after the damage are still read
    assert all(payload in everything for payload in recovered)


def test_garbage_and_missing_logs_fail_clearly(tmp_path):
    (tmp_path / "junk.mcap").write_bytes(b"this is not mcap at all")
    reader = LogReader(tmp_path / "junk.mcap")
    assert list(reader.iter_raw()) == [] and reader.reports[0].damage
    with pytest.raises(LogError, match="no such log"):
        LogReader(tmp_path / "missing.mcap")
    (tmp_path / "empty").mkdir()
    with pytest.raises(LogError, match="no .mcap files"):
        LogReader(tmp_path / "empty")


def test_filters_by_key_time_and_episode(tmp_path):
    writer = McapLogWriter(tmp_path / "log.mcap")
    record_session(writer, ticks=30)
    writer.close()
    clocks = list(LogReader(tmp_path / "log.mcap", keys=["pushlab/*/sim/clock"]).iter_raw())
    assert len(clocks) == 30
    window = list(LogReader(tmp_path / "log.mcap", keys=["pushlab/c/sim/clock"], start_ns=33_000_000 * 10,
                            end_ns=33_000_000 * 19).iter_raw())
    assert [m.publish_time_ns // 33_000_000 for m in window] == list(range(10, 20))
    episode = list(LogReader(tmp_path / "log.mcap", keys=["pushlab/c/sim/clock"], episode="e1").iter_raw())
    assert [m.publish_time_ns // 33_000_000 for m in episode] == list(range(10, 20))
    with pytest.raises(LogError, match="episode 'e9'"):
        list(LogReader(tmp_path / "log.mcap", episode="e9").iter_raw())


def test_a_streamed_file_keeps_every_byte_and_drops_what_it_wrote_from_the_cache_window_by_window(tmp_path, monkeypatch):
    """Each window written, the file asks the kernel to write out and drop the pages behind it (from one window
    back); what it holds afterwards is exactly what was written."""
    import os

    from replay.writer import StreamedFile

    advised = []
    real_fadvise = os.posix_fadvise
    monkeypatch.setattr(os, "posix_fadvise",
                        lambda fd, offset, length, advice: (advised.append((offset, length, advice)),
                                                            real_fadvise(fd, offset, length, advice))[1])
    monkeypatch.setattr(StreamedFile, "DROP_WINDOW_BYTES", 1000)
    pieces = [bytes([k]) * 300 for k in range(12)]  # 3600 bytes: windows close after 1200, 2400 and 3600
    with StreamedFile(tmp_path / "out.bin") as stream:
        for piece in pieces:
            assert stream.write(piece) == len(piece)
    assert (tmp_path / "out.bin").read_bytes() == b"".join(pieces)
    assert advised == [(0, 0, os.POSIX_FADV_DONTNEED), (200, 0, os.POSIX_FADV_DONTNEED),
                       (1400, 0, os.POSIX_FADV_DONTNEED)]
