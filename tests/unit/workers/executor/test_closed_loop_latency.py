"""`pushlab bench mpc`'s closed-loop latency: each arm command paired with the main job's proxy's track of its frame
in a recording."""

from __future__ import annotations

from bus import InMemoryBus
from replay.writer import McapLogWriter
from schemas.base import Header
from schemas.perception import TrackedObject
from schemas.sim import ArmCommand
from schemas.topics import ARM_COMMAND, PERCEPTION_TRACK
from workers.executor.bench import closed_loop_latency_ms
from workers.executor.episode import EpisodeConfig


def test_commands_pair_with_the_main_jobs_proxy_and_the_others_only_when_asked(tmp_path):
    writer = McapLogWriter(tmp_path / "log")
    bus = InMemoryBus("c", "test")
    bus.subscribe_raw("pushlab/**", writer.write)
    main_proxy = EpisodeConfig().proxy
    for frame in range(4):
        stamp = Header(stamp_ns=frame * 66_000_000)
        bus.publish(PERCEPTION_TRACK, TrackedObject(header=stamp, proxy="centroid", detected=True))
        if frame < 3:  # the main job's proxy has no track of the last frame
            bus.publish(PERCEPTION_TRACK, TrackedObject(header=stamp, proxy=main_proxy, detected=True))
        bus.publish(ARM_COMMAND["l"], ArmCommand(header=stamp, tick=frame, v_x_mps=0.01))
    bus.publish(ARM_COMMAND["l"], ArmCommand(header=Header(stamp_ns=0), tick=9))  # no motion: not a law's command
    writer.close()
    latencies = closed_loop_latency_ms(tmp_path / "log")
    assert len(latencies) == 3 and all(latency >= 0.0 for latency in latencies)
    assert len(closed_loop_latency_ms(tmp_path / "log", proxy="centroid")) == 4
