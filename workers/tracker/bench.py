"""`pushlab bench perception`: ms per 640 x 480 frame for segmentation and for each proxy, on one core.

Frames: the simulator renders a table with five library objects (Kinect depth noise on), which are nudged between
frames so no two frames are alike. The process is pinned to one CPU core for the measurement (the budget:
segmentation plus one proxy within 15 ms median, to keep up with a 30 Hz camera). Segmentation is timed as the
segmenter worker runs it, the table searched for once and kept while it holds for the worker's
``table_kept_frames`` (`workers.segmenter.table.TableMemory`), and beside it with the table searched for in every
frame.
"""

from __future__ import annotations

import os
import time

import numpy as np

from bus.measurement import stats_ms
from workers.segmenter.cloud import Intrinsics
from workers.segmenter.segmentation import segment
from workers.segmenter.table import TableMemory
from workers.segmenter.worker import SegmenterWorkerConfig
from workers.tracker.proxies import ProxyInput, make_proxy, proxy_names


def run(quick: bool = False) -> list[dict]:
    from workers.sim.bench import rendered_frames

    frames, config = rendered_frames(10 if quick else 60)
    intrinsics = Intrinsics(config.fx, config.fy, config.cx, config.cy)
    pinned = None
    if hasattr(os, "sched_setaffinity"):
        previous = os.sched_getaffinity(0)
        pinned = min(previous)
        os.sched_setaffinity(0, {pinned})
    try:
        segment(frames[0].depth_m, intrinsics, frames[0].optical_pose, frames[0].self_mask)  # warm-up
        segmentation_s, results = [], []
        tables = TableMemory(SegmenterWorkerConfig().table_kept_frames)
        for index, frame in enumerate(frames):
            started = time.perf_counter()
            result = segment(frame.depth_m, intrinsics, frame.optical_pose, frame.self_mask,
                             known_table=tables.known(index))
            segmentation_s.append(time.perf_counter() - started)
            tables.remember(result.table)
            results.append(result)
        searched_s = []  # a pass of its own, so that neither pass finds the other's frame in the caches
        for frame in frames:
            started = time.perf_counter()
            segment(frame.depth_m, intrinsics, frame.optical_pose, frame.self_mask)
            searched_s.append(time.perf_counter() - started)
        rows = [{"bench": "perception.segmentation", "image": "640x480", "frames": len(frames), "cpu_core": pinned,
                 "clusters_per_frame": round(float(np.mean([len(r.clusters) for r in results])), 2),
                 "ms_per_frame": stats_ms(segmentation_s, digits=2),
                 "table_searched_in": sum(not r.table.kept for r in results),
                 "ms_per_frame_table_searched_every_frame": stats_ms(searched_s, digits=2)}]
        segmentation_median = float(np.median(segmentation_s))
        for name in proxy_names():
            proxy = make_proxy(name)
            samples = []
            for frame, result in zip(frames, results):
                cluster = result.clusters[0]
                started = time.perf_counter()
                try:
                    proxy.estimate(ProxyInput(cluster, frame.rgb))
                except Exception:  # noqa: BLE001  (a failed fit still costs its time)
                    pass
                samples.append(time.perf_counter() - started)
            total_ms = 1e3 * (segmentation_median + float(np.median(samples)))
            rows.append({"bench": "perception.proxy", "proxy": name, "ms_per_frame": stats_ms(samples, digits=2),
                         "segmentation_plus_proxy_median_ms": round(total_ms, 2), "target_ms": 15.0,
                         "meets_target": total_ms <= 15.0})
        return rows
    finally:
        if pinned is not None:
            os.sched_setaffinity(0, previous)
