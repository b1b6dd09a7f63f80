"""The object tracker (ch. 3.3): single-object tracking over the segmenter's clusters, seen through a perceptual
proxy (`proxies`, a registry of plug-ins). `tracker` is pure; `worker` is the bus adapter; `bench` is ``pushlab
bench perception``. The evaluation against the ground truth is system-level:
`workers.experiments.perception_evaluation` (``pushlab eval perception``)."""

from workers.worker_registry import WorkerEntry

WORKERS = (WorkerEntry(
    name="tracker", command="tracker", help="the object tracker worker (perceptual proxies)",
    worker="workers.tracker.worker:Tracker", config="workers.tracker.worker:TrackerWorkerConfig",
    config_name="tracker"),)
