"""The demo publisher: a synthetic RGB-D table scene (`pushlab demo --synthetic`), no simulator needed."""

from workers.worker_registry import Flag, WorkerEntry

WORKERS = (WorkerEntry(
    name="demo", command="demo-publisher",
    help="the demo publisher worker alone (what `pushlab demo --synthetic` starts)",
    worker="workers.demo.worker:Demo", config="workers.demo.worker:DemoConfig", config_name="demo",
    flags=(Flag("--duration-s", "duration_s", dict(type=float)), Flag("--rate-hz", "rate_hz", dict(type=float)),
           Flag("--seed", "seed", dict(type=int)))),)
