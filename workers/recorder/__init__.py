"""The recorder worker: every message under ``pushlab/**`` to MCAP."""

from workers.worker_registry import Flag, WorkerEntry

WORKERS = (WorkerEntry(
    name="recorder", command="record", help="record every message under pushlab/** to MCAP",
    worker="workers.recorder.worker:Recorder", config="workers.recorder.worker:RecorderConfig", config_name="record",
    flags=(Flag("--out", "out",
                dict(help="MCAP file or directory ({run}: a UTC run name); default datasets/runs/{run}")),
           Flag("--name", "name", dict(help="worker name, for several recorders on one network (default recorder)")),
           Flag("--key-expr", "key_expr", dict(help="what to record (default pushlab/**)")),
           Flag("--rotate-mb", "rotate_mb", dict(type=float, help="start a new file after this many MiB")),
           Flag("--rotate-s", "rotate_s", dict(type=float, help="start a new file after this many seconds")),
           Flag("--compression", "compression", dict(choices=["none", "lz4", "zstd"],
                                                     help="chunk compression (default lz4)")))),)
