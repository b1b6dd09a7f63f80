"""The ``pushlab`` command: one sub-command per job, each a small function over the packages.

    pushlab demo                 the main job: router + recorder + demo publisher, then the log's summary
    pushlab up [SERVICE ...]     the services of compose.yaml as local processes
    pushlab router               the embedded Zenoh router (tcp/127.0.0.1:7447)
    pushlab record --out PATH    record every message to MCAP
    pushlab replay PATH          publish a log into the bus
    pushlab info PATH            per-key counts, schemas, time span, manifest, episodes
    pushlab export PATH          recorded pushes to Parquet (one row per control tick)
    pushlab echo KEY             print decoded messages live
    pushlab topics               list what is flowing (or --declared: the topic registry)
    pushlab sim                  the PR2 simulator worker (lockstep by default)
    pushlab segmenter            the table-top segmenter worker
    pushlab tracker              the object tracker worker
    pushlab executor             the behaviour executor worker
    pushlab episode              one push-to-goal episode (the main job's client)
    pushlab health [NAME]        exit 0 when worker NAME (or, with --router, the router) is up
    pushlab demo-publisher       the synthetic RGB-D publisher worker
    pushlab bench AREA           benchmarks, JSON lines (bus, experiment, learner, recorder, replay, sim, perception,
                                 singulation,
                                 mpc)
    pushlab eval perception      every proxy on every object against the ground truth: table, CSV, PNG
                                 (--contact: while each primitive pushes it, before, in and after contact;
                                 --contact --from-logs: one proxy run again on a recorded run's frames)
    pushlab eval contact-learning  ch. 4.3's leave-one-object-out validation of the contact learner: Table 8
    pushlab run EXPERIMENT       explore (ch. 3.6), compare-controllers (ch. 5.2), collect-contacts (ch. 4.2),
                                 contact-eval (ch. 4.4), singulate (ch. 2.3.2), resumable, --cells N
    pushlab results compare A B  a rerun's results folder against another (tables and attempts): exit 0 identical
    pushlab singulate --scene F  one scene file singulated by the running workers, belief beside truth
    pushlab singulation          the singulation planner worker (planning/singulate, ch. 2)
    pushlab learn contact LOGS   train the contact learner's models from recorded pushes (ch. 4)
    pushlab learner contact      the contact learner worker (learn/contact/score; --model M, or --learn)

The worker commands (record, demo-publisher, sim, segmenter, tracker, executor, episode, learner, singulation) are built from the worker
registry (`workers.worker_registry`). Every sub-command that touches the bus takes ``--connect --listen --mode
--cell``. Usage errors exit 2.
"""

from __future__ import annotations

import argparse
import faulthandler
import json
import logging
import os
import signal
import sys
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import msgspec

from bus.config import add_bus_arguments, bus_config_from_args, open_bus
from bus.errors import BusError

log = logging.getLogger("pushlab")

@dataclass(frozen=True)
class Command:
    """A sub-command: its one-line help, a function adding its arguments, and the function running it."""

    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


COMMANDS: dict[str, Command] = {}


def register_command(name: str, help_text: str, add_arguments, run) -> None:
    """Adds a sub-command; a later package adds its own the same way (``pushlab run explore`` ...)."""
    if name in COMMANDS:
        raise ValueError(f"pushlab command {name!r} is registered twice")
    COMMANDS[name] = Command(help_text, add_arguments, run)


class _Stop:
    """SIGINT/SIGTERM set an event instead of raising, so every command shuts down the same ordered way."""

    def __init__(self) -> None:
        self.event = threading.Event()

    def __enter__(self) -> threading.Event:
        self._previous = {s: signal.signal(s, lambda *_: self.event.set()) for s in (signal.SIGINT, signal.SIGTERM)}
        return self.event

    def __exit__(self, *exc) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)


def _compose_path(args) -> Path:
    path = Path(args.file) if args.file else Path(os.environ.get("PUSHLAB_COMPOSE", "compose.yaml"))
    if not path.exists():
        raise SystemExit(f"pushlab: no compose file at {path} (run from the repository or pass --file)")
    return path


# --- up / demo ---------------------------------------------------------------------------------------------------------
def _up_arguments(parser):
    parser.add_argument("services", nargs="*", help="services to start (with their dependencies); all by default")
    parser.add_argument("-f", "--file", help="compose file (default ./compose.yaml, env PUSHLAB_COMPOSE)")
    parser.add_argument("--exit-code-from", metavar="SERVICE",
                        help="stop everything when SERVICE exits and return its exit code")
    parser.add_argument("--profile", action="append", default=None,
                        help="also start the services of this compose profile (repeatable; env COMPOSE_PROFILES)")


def _up(args) -> int:
    from workers.launcher import Launcher, LauncherError, load_compose

    path = _compose_path(args)
    try:
        specs = load_compose(path)
        launcher = Launcher(specs, path.parent.resolve())
        with _Stop() as stop:
            profiles = args.profile or [p for p in os.environ.get("COMPOSE_PROFILES", "").split(",") if p]
            return launcher.run(args.services or None, exit_code_from=args.exit_code_from, stop=stop,
                                profiles=tuple(profiles))
    except LauncherError as error:
        print(f"pushlab up: {error}", file=sys.stderr)
        return 2


register_command("up", "run the services of compose.yaml as local processes", _up_arguments, _up)


def _demo_arguments(parser):
    parser.add_argument("-f", "--file", help="compose file (default ./compose.yaml)")
    parser.add_argument("--out", help="recording directory (default datasets/runs/push-<UTC time>)")
    parser.add_argument("--synthetic", action="store_true",
                        help="the synthetic RGB-D publisher instead of the robot (no simulator, seconds)")
    parser.add_argument("--duration", type=float, help="--synthetic: sim seconds it publishes (default 5)")


# The main job's simulator runs in lockstep, rendering every other tick (15 Hz); the executor reads the frame timing
# from the sim clock. It waits for the executor's command of every tick (up to 120 s, as the experiments' cells do):
# with the 1 s default it ticked on its own while the executor reset the tracker and waited for the first frame, so
# the episode depended on the wall clock (measured: starts 2 ticks apart from run to run, the tracked final error 1.9
# or 2.0 cm); waiting, two runs give the same control records to the last bit. The caller's environment wins.
MAIN_JOB_ENV = {"PUSHLAB_SIM_LOCKSTEP": "true", "PUSHLAB_SIM_RENDER": "true", "PUSHLAB_SIM_OBJECTS": "[]",
                "PUSHLAB_SIM_CAMERA_EVERY_TICKS": "2", "PUSHLAB_SIM_LOCKSTEP_TIMEOUT_S": "120"}


def _demo(args) -> int:
    from workers.launcher import Launcher, LauncherError, load_compose
    from workers.recorder.worker import run_name

    path = _compose_path(args)
    kind = "demo" if args.synthetic else "push"
    out = Path(args.out or (path.parent / "datasets" / "runs" / f"{kind}-{run_name()}")).resolve()
    environ = dict(os.environ)  # the services' environment; this process's stays as it is
    environ["PUSHLAB_RECORD_OUT"] = str(out)
    if args.duration is not None:
        environ["PUSHLAB_DEMO_DURATION_S"] = str(args.duration)
    if not args.synthetic:
        environ = {**MAIN_JOB_ENV, **environ, "PUSHLAB_EPISODE_OUT": str(out)}
    services = (["router", "recorder", "demo"] if args.synthetic else
                ["router", "recorder", "sim", "segmenter", "tracker", "executor", "episode"])
    try:
        launcher = Launcher(load_compose(path, environ), path.parent.resolve(), environ=environ)
        with _Stop() as stop:
            code = launcher.run(services, exit_code_from=services[-1], stop=stop)
    except LauncherError as error:
        print(f"pushlab demo: {error}", file=sys.stderr)
        return 2
    if not out.exists():
        print(f"pushlab demo: no recording was written to {out}", file=sys.stderr)
        return 1
    _print_summary(out)
    print(f"\nrecorded to {out}  (open it in Foxglove, or: pushlab info {out})")
    return code


register_command("demo", "the main job: one recorded push-to-goal episode of the local stack, then its summary",
                 _demo_arguments, _demo)


# --- router / record / replay ------------------------------------------------------------------------------------------
def _router_arguments(parser):
    parser.add_argument("--listen", action="append", metavar="ENDPOINT",
                        help="endpoint to listen on (repeatable; default tcp/127.0.0.1:7447, env PUSHLAB_ROUTER_LISTEN)")
    parser.add_argument("--connect", action="append", metavar="ENDPOINT", help="other routers to connect to")


def _router(args) -> int:
    from bus.zenoh_bus import Router

    listen = args.listen or [e for e in os.environ.get("PUSHLAB_ROUTER_LISTEN", "").split(",") if e] or None
    # the stop is set up before the router listens: a client can find it (and stop it) before it says so
    with _Stop() as stop:
        try:
            router = Router(listen=listen, connect=args.connect)
        except BusError as error:
            print(f"pushlab router: {error}", file=sys.stderr)
            return 1
        print(f"router listening on {', '.join(router.listen)}", flush=True)
        stop.wait()
        router.close()
    print("router stopped", flush=True)
    return 0


register_command("router", "the embedded Zenoh router", _router_arguments, _router)


def _replay_arguments(parser):
    parser.add_argument("path", help="an .mcap file or a directory of rotated files")
    speed = parser.add_mutually_exclusive_group()
    speed.add_argument("--rate", type=float, default=1.0, help="speed factor over the recorded times (default 1)")
    speed.add_argument("--fast", action="store_true", help="as fast as possible")
    parser.add_argument("--key", action="append", metavar="KEY_EXPR", help="replay only these keys (repeatable)")
    parser.add_argument("--episode", help="replay only this episode")
    parser.add_argument("--start-ns", type=int, help="first publish time to replay")
    parser.add_argument("--end-ns", type=int, help="last publish time to replay")
    parser.add_argument("--wait-subscribers", type=float, default=5.0, metavar="SECONDS",
                        help="wait this long for a subscriber (a recorder, a learner) before publishing (default 5)")
    add_bus_arguments(parser)


def _replay(args) -> int:
    from replay.player import replay
    from replay.reader import LogError, LogReader

    try:
        reader = LogReader(args.path, keys=args.key, start_ns=args.start_ns, end_ns=args.end_ns, episode=args.episode)
    except LogError as error:
        print(f"pushlab replay: {error}", file=sys.stderr)
        return 2
    config = bus_config_from_args(args)
    # No shared memory: Zenoh puts payloads over 3 KB in the publisher's shared memory, which goes when this
    # short-lived process exits, and a subscriber still behind on reading them loses them (measured: a learner fed
    # by a fast replay lost up to 14 of its 24 plans).
    config.shared_memory = False
    with _Stop() as stop, open_bus(config, "replay") as bus:
        result = replay(reader, bus, rate=None if args.fast else args.rate, stop=stop,
                        wait_for_subscribers_s=args.wait_subscribers)
    for report in reader.reports:
        if not report.complete:
            print(f"pushlab replay: {report.path} is truncated ({report.damage}); replayed what was recovered",
                  file=sys.stderr)
    print(json.dumps(asdict(result)))
    return 0


register_command("replay", "publish a recorded log into the bus", _replay_arguments, _replay)


# --- info / echo / topics / health -------------------------------------------------------------------------------------
def _info_arguments(parser):
    parser.add_argument("path", help="an .mcap file or a directory of rotated files")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")


def _print_summary(path, as_json: bool = False, episodes_shown: int = 20) -> None:
    from replay.extract import list_episodes
    from replay.reader import summarize

    summary = summarize(path)
    episodes = list_episodes(path)
    if as_json:
        print(json.dumps({
            "messages": summary.messages, "recovered": summary.recovered,
            "files": [{"path": str(f.path), "messages": f.messages, "complete": f.complete, "damage": f.damage,
                       "skipped_chunks": f.skipped_chunks} for f in summary.files],
            "keys": {k: v.__dict__ for k, v in summary.keys.items()}, "metadata": summary.metadata,
            "episodes": [{"episode_id": e.episode_id, "cell": e.cell, "seed": e.seed, "start_ns": e.start_ns,
                          "end_ns": e.end_ns, "labels": e.labels, "description": e.description} for e in episodes]},
                         indent=1))
        return
    span_s = (summary.last_log_ns - summary.first_log_ns) / 1e9
    print(f"{summary.messages} messages on {len(summary.keys)} keys in {len(summary.files)} file(s), "
          f"{span_s:.2f} s of wall time")
    for report in summary.files:
        if report.complete:
            state = "complete"
        elif report.skipped_chunks:
            state = f"DAMAGED, {report.skipped_chunks} corrupt chunk(s) skipped, {report.messages} messages read"
        else:
            state = f"TRUNCATED, recovered {report.messages} messages ({report.damage})"
        print(f"  {report.path}: {state}")
    width = max([len(k) for k in summary.keys] + [3])
    print(f"\n{'key':<{width}}  {'count':>7}  {'MiB':>8}  {'sim s':>13}  schema")
    for key, entry in summary.keys.items():
        span = f"{entry.first_publish_ns / 1e9:.2f}-{entry.last_publish_ns / 1e9:.2f}"
        bad = f"  ({entry.undecodable} undecodable)" if entry.undecodable else ""
        print(f"{key:<{width}}  {entry.count:>7}  {entry.bytes / 2**20:>8.2f}  {span:>13}  {entry.schema}{bad}")
    if episodes:
        print(f"\n{len(episodes)} episode(s), {sum(not e.complete for e in episodes)} cut off before their end:")
        for episode in episodes[:episodes_shown]:
            end = "cut off" if episode.end_ns is None else f"{episode.end_ns / 1e9:.2f}"
            outcome = episode.labels.get("outcome", "")
            print(f"  {episode.cell}/{episode.episode_id}  {episode.start_ns / 1e9:.2f}-{end} s  {outcome}  "
                  f"{episode.description}")
        if len(episodes) > episodes_shown:
            print(f"  ... and {len(episodes) - episodes_shown} more (pushlab info --json lists them all)")
    manifest = summary.metadata.get("pushlab.manifest")
    if manifest:
        print("\nmanifest:")
        for name in ("git_commit", "host", "started_utc", "cell", "packages"):
            if name in manifest:
                print(f"  {name}: {manifest[name]}")
    workers = {k.split(".", 2)[-1]: v for k, v in summary.metadata.items() if k.startswith("pushlab.worker.")}
    for name, data in sorted(workers.items()):
        print(f"  worker {name}: seed={data.get('seed')} config={data.get('config')}")


def _info(args) -> int:
    from replay.reader import LogError

    try:
        _print_summary(args.path, args.json)
    except LogError as error:
        print(f"pushlab info: {error}", file=sys.stderr)
        return 2
    return 0


register_command("info", "summarise a recorded log", _info_arguments, _info)


def _results_arguments(parser):
    parser.add_argument("action", choices=["compare"], help="compare: two results folders, tables and attempts")
    parser.add_argument("a", help="a results folder (datasets/results/<name>/, or a rerun's --results)")
    parser.add_argument("b", help="the results folder to compare it with")
    parser.add_argument("--tolerance", type=float, default=0.0, help="numbers this close (absolute) are equal")
    parser.add_argument("--json", action="store_true", help="print the comparison as JSON")


def _results(args) -> int:
    """Exit 0 when the folders are identical (within the tolerance), 1 when they differ, 2 when one is missing or its
    records cannot be read."""
    import gzip

    from workers.experiments.results_comparison import compare_results, format_comparison

    try:
        comparison = compare_results(Path(args.a), Path(args.b), args.tolerance)
    except FileNotFoundError as error:
        print(f"pushlab results: {error}", file=sys.stderr)
        return 2
    except (EOFError, gzip.BadGzipFile, json.JSONDecodeError) as error:
        print(f"pushlab results: a cut-off or damaged attempts.jsonl.gz: {error}", file=sys.stderr)
        return 2
    print(json.dumps(comparison.to_json(), indent=1) if args.json else format_comparison(comparison, args.a, args.b))
    return 0 if comparison.identical else 1


register_command("results", "results folders: compare a rerun with the results kept in git", _results_arguments,
                 _results)


def _export_arguments(parser):
    parser.add_argument("path", help="an .mcap file or a directory of logs (an experiment's logs/, say)")
    parser.add_argument("--parquet", required=True, metavar="FILE", help="the Parquet file to write")
    parser.add_argument("--where", action="append", default=[], metavar="LABEL=VALUE",
                        help="only the episodes with this label (repeatable: object=mug primitive=overhead_push)")


def _export(args) -> int:
    from replay.pushes import iter_pushes, write_parquet
    from replay.reader import LogError

    where = {}
    for item in args.where:
        name, equals, value = item.partition("=")
        if not equals or not name:
            print(f"pushlab export: --where takes LABEL=VALUE, not {item!r}", file=sys.stderr)
            return 2
        where[name] = value
    try:
        pushes = list(iter_pushes(args.path, where))
        path = write_parquet(pushes, args.parquet)
    except (LogError, ValueError) as error:
        print(f"pushlab export: {error}", file=sys.stderr)
        return 2
    print(f"{len(pushes)} push(es), {sum(len(p.ticks) for p in pushes)} control ticks -> {path}")
    return 0


register_command("export", "recorded pushes (one row per control tick) to Parquet, for pandas and polars",
                 _export_arguments, _export)


def _echo_arguments(parser):
    parser.add_argument("key", help="key expression: a path like sensors/camera/info in this cell, or a full "
                                    "pushlab/... key expression")
    parser.add_argument("-n", "--count", type=int, help="exit after this many messages")
    parser.add_argument("--max-bytes", type=int, default=2000, help="truncate each printed message (default 2000)")
    add_bus_arguments(parser)


def _echo(args) -> int:
    from bus import codec

    config = bus_config_from_args(args)
    key_expr = args.key if args.key.startswith("pushlab/") else f"pushlab/{config.cell}/{args.key}"
    seen = threading.Event()
    count = [0]
    lock = threading.Lock()

    def show(sample) -> None:
        meta = sample.meta
        message_type = codec.type_of(meta)
        if message_type is not None:
            try:
                text = json.dumps(msgspec.to_builtins(codec.decode(sample.payload, message_type, sample.key)))
            except BusError as error:
                text = f"<undecodable: {error}>"
        else:
            text = sample.payload[: args.max_bytes].decode("utf-8", "replace")
        with lock:
            if args.count and count[0] >= args.count:
                return
            count[0] += 1
            print(f"{sample.key} [{meta.schema if meta else sample.encoding}] {text[: args.max_bytes]}", flush=True)
            if args.count and count[0] >= args.count:
                seen.set()

    with _Stop() as stop, open_bus(config, "echo") as bus:
        bus.subscribe_raw(key_expr, show)
        while not stop.is_set() and not seen.is_set():
            stop.wait(0.1)
    return 0


register_command("echo", "print decoded messages live", _echo_arguments, _echo)


def _topics_arguments(parser):
    parser.add_argument("--declared", action="store_true", help="list the topic registry instead of live traffic")
    parser.add_argument("--seconds", type=float, default=2.0, help="how long to listen (default 2)")
    add_bus_arguments(parser)


def _topics(args) -> int:
    from schemas.topics import TOPICS, Topic

    if args.declared:
        for entry in TOPICS:
            if isinstance(entry, Topic):
                print(f"{entry.path:<28} {entry.type.schema_name:<38} {entry.delivery.value:<8} {entry.doc}")
            else:
                print(f"{entry.path:<28} {entry.request.schema_name} -> {entry.reply.schema_name}  (service) {entry.doc}")
        return 0
    seen: dict[str, list] = {}
    lock = threading.Lock()

    def count(sample) -> None:
        meta = sample.meta
        with lock:
            entry = seen.setdefault(sample.key, [0, 0, meta.schema if meta else f"raw ({sample.encoding})"])
            entry[0] += 1
            entry[1] += len(sample.payload)

    with _Stop() as stop, open_bus(bus_config_from_args(args), "topics") as bus:
        bus.subscribe_raw("pushlab/**", count)
        stop.wait(args.seconds)
    with lock:
        for key in sorted(seen):
            n, size, schema = seen[key]
            print(f"{key:<48} {n / args.seconds:>8.1f} msg/s {size / args.seconds / 1e6:>8.3f} MB/s  {schema}")
    if not seen:
        print(f"nothing received in {args.seconds:g} s")
    return 0


register_command("topics", "list what is flowing on the bus", _topics_arguments, _topics)


def _health_arguments(parser):
    parser.add_argument("name", nargs="?", help="worker name announced alive (recorder, demo, ...)")
    parser.add_argument("--router", action="store_true", help="check that a router answers on --connect")
    parser.add_argument("--timeout", type=float, default=2.0)
    add_bus_arguments(parser)


def _health(args) -> int:
    from bus.zenoh_bus import probe_router

    config = bus_config_from_args(args)
    if args.router:
        return 0 if probe_router(config.connect, args.timeout) else 1
    if not args.name:
        print("pushlab health: give a worker name or --router", file=sys.stderr)
        return 2
    try:
        with open_bus(config, "health") as bus:
            deadline = time.monotonic() + args.timeout
            while time.monotonic() < deadline:
                if args.name in bus.alive(timeout_s=min(1.0, args.timeout)):
                    return 0
                time.sleep(0.1)
    except BusError as error:
        print(f"pushlab health: {error}", file=sys.stderr)
    return 1


register_command("health", "exit 0 when a worker (or the router) is up", _health_arguments, _health)


# --- learn -------------------------------------------------------------------------------------------------------------
def _learn_arguments(parser):
    parser.add_argument("learner", choices=["contact"], help="contact: where to push (ch. 4)")
    parser.add_argument("datasets", nargs="+", help="MCAP logs or folders of them (pushlab run collect-contacts)")
    parser.add_argument("--out", required=True,
                        help="the model file (with --kind), or a folder for straight.npz and rotate.npz")
    parser.add_argument("--kind", choices=["straight", "rotate"], help="one push kind (default both)")
    parser.add_argument("--score", choices=["tracked", "true"], default="tracked",
                        help="train on the score from the recorded track (default) or from truth")
    parser.add_argument("--where", nargs="*", default=None, metavar="LABEL=VALUE",
                        help="the pushes to learn from, by episode label (default experiment=collect_contacts)")
    parser.add_argument("--exclude", nargs="*", default=[], metavar="OBJECT", help="leave these objects out")
    parser.add_argument("--stopped-early", choices=["penalised", "dropped", "as_measured"], default="penalised",
                        help="pushes the monitor stopped before their time: scored as failures (default), left out, "
                             "or as measured")
    parser.add_argument("--hold-out-each", action="store_true",
                        help="also one model per object trained without it: <out>/hold_out/<object>/<kind>.npz")


def _learn(args) -> int:
    from workers.learners.contact.dataset import DEFAULT_WHERE, examples_from_logs
    from workers.learners.contact.learner import train
    from workers.learners.contact.model import ModelError

    where = DEFAULT_WHERE if args.where is None else dict(item.split("=", 1) for item in args.where)
    started = time.monotonic()
    examples = [e for e in examples_from_logs(args.datasets, where) if e.object not in args.exclude]
    kinds = [args.kind] if args.kind else ["straight", "rotate"]
    out = Path(args.out)
    sources = [str(Path(d)) for d in args.datasets]
    try:
        for kind in kinds:
            model = train(examples, kind, score=args.score, stopped_early=args.stopped_early, sources=sources)
            path = model.save(out if args.kind else out / f"{kind}.npz")
            print(f"{kind}: {model.metadata['examples']} pushes ({model.metadata['stopped_early_examples']} stopped "
                  f"early, {args.stopped_early}) of {', '.join(model.metadata['objects'])}, "
                  f"{len(model.support)} support vectors -> {path} ({model.version})")
            if args.hold_out_each:
                for name in model.metadata["objects"]:
                    held = train([e for e in examples if e.object != name], kind, score=args.score,
                                 stopped_early=args.stopped_early, sources=sources)
                    held.metadata["held_out"] = name
                    held.save(out.parent / "hold_out" / name / f"{kind}.npz" if args.kind
                              else out / "hold_out" / name / f"{kind}.npz")
    except ModelError as error:
        print(f"pushlab learn: {error}", file=sys.stderr)
        return 1
    print(f"trained in {time.monotonic() - started:.1f} s (reading the logs included)")
    return 0


register_command("learn", "train a learner from recorded logs (contact: ch. 4)", _learn_arguments, _learn)


# --- workers and bench --------------------------------------------------------------------------------------------------
def _register_workers() -> None:
    """One command per registered worker (`workers.worker_registry`): ``--config``, its flags, the bus flags."""
    from workers.base import run_worker
    from workers.worker_registry import worker_entries

    for entry in worker_entries():
        def add_arguments(parser, entry=entry) -> None:
            entry.add_arguments(parser)
            add_bus_arguments(parser)

        def run(args, entry=entry) -> int:
            config = entry.load_config(file=args.config, overrides=entry.overrides(args))
            return run_worker(entry.make(config), bus_config_from_args(args))

        register_command(entry.command, entry.help, add_arguments, run)


_register_workers()


def _bench_arguments(parser):
    from workers.bench import BENCHMARKS

    parser.add_argument("area", choices=sorted(BENCHMARKS), help="what to measure")
    parser.add_argument("--quick", action="store_true", help="fewer iterations (a smoke run)")


def _bench(args) -> int:
    from workers.bench import benchmark

    for result in benchmark(args.area)(quick=args.quick):
        print(json.dumps(result), flush=True)
    return 0


register_command("bench", "benchmarks (JSON lines)", _bench_arguments, _bench)


def _eval_arguments(parser):
    parser.add_argument("area", choices=["perception", "contact-learning"],
                        help="perception: every proxy against the ground truth; contact-learning: ch. 4.3's "
                             "leave-one-object-out validation of the contact learner on recorded pushes (--logs)")
    parser.add_argument("--logs", nargs="*", default=["datasets/experiments/collect-contacts/logs"],
                        help="contact-learning: the logs of pushlab run collect-contacts")
    parser.add_argument("--results", help="contact-learning and --contact: where the tables and figures to keep go, "
                                          "with the command and commit (default datasets/results/contact-learning, "
                                          "datasets/results/eval-contact)")
    parser.add_argument("--objects", nargs="*", help="perception: library objects (all by default); "
                                                     "contact-learning: the objects left out in turn, the tables' "
                                                     "columns (default every object in the logs; the others' pushes "
                                                     "are trained on in every fold)")
    parser.add_argument("--out", help="folder for the CSV and the PNG (default datasets/eval/perception)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-noise", action="store_true", help="turn the Kinect depth noise off")
    parser.add_argument("--static-frames", type=int, default=20)
    parser.add_argument("--push-ticks", type=int, default=60)
    parser.add_argument("--contact", action="store_true",
                        help="every proxy while each push primitive pushes each object of ch. 3 and 4, per phase "
                             "(before contact, in contact, after); --out defaults to datasets/eval/contact")
    parser.add_argument("--record", help="--contact: record every message of the pushes to MCAP in this folder")
    parser.add_argument("--from-logs", help="--contact: no rendering; the tracker run again on the frames of a run "
                                            "recorded with --record, one proxy (--proxy) with --proxy-option's")
    parser.add_argument("--proxy", default="registered_model", help="--from-logs: the proxy to run again")
    parser.add_argument("--proxy-option", action="append", default=[], metavar="NAME=VALUE",
                        help="--from-logs: a keyword of the proxy's constructor, e.g. max_motion_m=0.03 (repeatable)")


def _eval(args) -> int:
    if args.area == "contact-learning":
        from replay.reader import LogError
        from workers.experiments.contact_learning import evaluate_contact_learning
        from workers.experiments.results import markdown_table, results_dir

        results = Path(args.results) if args.results else results_dir("contact-learning")
        try:
            tables = evaluate_contact_learning(args.logs, results, Path(args.out or "datasets/eval/contact-learning"),
                                               objects=args.objects)
        except (LogError, ValueError) as error:  # no such log, no pushes in it, an object it does not hold
            print(f"pushlab eval contact-learning: {error}", file=sys.stderr)
            return 2
        for table in tables:
            print(f"{table.title}\n{markdown_table(table.rows)}\n")
        print(f"written: {results}")
        return 0
    if args.contact:
        from workers.experiments.contact_evaluation import evaluate_contact as evaluate, format_table

        from workers.experiments.results import results_dir

        out = Path(args.out or "datasets/eval/contact")
        if args.from_logs:
            run = lambda: replayed_contact(Path(args.from_logs), out, args.proxy, args.proxy_option)  # noqa: E731
        else:
            run = lambda: evaluate(args.objects, out, seed=args.seed,  # noqa: E731
                                   results=Path(args.results) if args.results else results_dir("eval-contact"),
                                   record=Path(args.record) if args.record else None)
        written = [out / "contact_eval.csv", out / "contact_eval.png"]
    else:
        from workers.experiments.perception_evaluation import evaluate, format_table

        out = Path(args.out or "datasets/eval/perception")
        run = lambda: evaluate(args.objects, out, seed=args.seed, depth_noise=not args.no_noise,  # noqa: E731
                               static_frames=args.static_frames, push_ticks=args.push_ticks)
        written = [out / "perception_eval.csv", out / "perception_eval.png"]
    try:
        rows = run()
    except ValueError as error:
        print(f"pushlab eval: {error}", file=sys.stderr)
        return 2
    print(format_table(rows))
    print("written: " + ", ".join(map(str, written)))
    return 0


def replayed_contact(logs: Path, out: Path, proxy: str, options: list[str]):
    """`replay_contact` with the ``NAME=VALUE`` ``options`` (each value read as JSON, else kept as text)."""
    from workers.experiments.contact_evaluation import replay_contact

    parsed = {}
    for option in options:
        name, equals, value = option.partition("=")
        if not equals or not name:
            raise ValueError(f"--proxy-option {option!r}: give NAME=VALUE")
        try:
            parsed[name] = json.loads(value)
        except json.JSONDecodeError:
            parsed[name] = value
    if not Path(logs).exists():
        raise ValueError(f"no log at {logs}")
    return replay_contact(logs, out, proxy, parsed)


register_command("eval", "evaluate against the simulator's ground truth (perception) or offline (contact-learning)",
                 _eval_arguments, _eval)


def _run_arguments(parser):
    parser.add_argument("experiment", choices=list(EXPERIMENT_RUNS),
                        help="explore: ch. 3.6, Tables 6-7, Figure 28; compare-controllers: ch. 5.2, Figure 42; "
                             "collect-contacts: ch. 4.2, the pushes the contact learner trains on; contact-eval: "
                             "ch. 4.4, learned vs random contacts, Figures 38-39; singulate: ch. 2.3.2, Tables 1-5")
    parser.add_argument("--objects", nargs="*", help="library objects (default: the chapter's)")
    parser.add_argument("--out", help="results folder (default datasets/experiments/<experiment>); reruns resume")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cells", type=int, default=1, help="robot cells run in parallel, one object each")
    parser.add_argument("--attempts", type=int, default=3, help="explore: attempts per behaviour")
    parser.add_argument("--arms", nargs="*", default=["l", "r"], help="explore: the arms to try")
    parser.add_argument("--proxies", nargs="*", help="explore: proxies (default the four of ch. 3); "
                                                     "compare-controllers: the one proxy (default feature_points)")
    parser.add_argument("--primitives", nargs="*", help="explore: primitives (default all four)")
    parser.add_argument("--trials", type=int, default=10, help="compare-controllers: trials per object")
    parser.add_argument("--straight", type=int, default=30, help="collect-contacts: straight pushes per object")
    parser.add_argument("--rotate", type=int, default=57, help="collect-contacts: rotate pushes per object")
    parser.add_argument("--pushes", type=int, default=15,
                        help="contact-eval: pushes per object, kind and method (default 15, the thesis's)")
    parser.add_argument("--full-length", action="store_true",
                        help="collect-contacts, contact-eval: every push runs its 5 s though the hand hides the object "
                             "(ch. 4.2's trials of consistent length); default: stopped after 3 s hidden, as the "
                             "shipped models and results ran")
    parser.add_argument("--models", default="datasets/models/contact",
                        help="contact-eval: the contact models (with hold_out/<object>/ for the collection's objects)")
    parser.add_argument("--sets", nargs="*", help="singulate: scene sets (default all five: 2-low-texture, "
                                                  "3-low-texture, 2-high-texture, 5-low-texture, 6-mixed)")
    parser.add_argument("--methods", nargs="*", help="singulate: methods (default guided(4) guided(8) rand_icp fixed)")
    parser.add_argument("--scenes", type=int, default=5, help="singulate: scenes per set (the thesis's 5); --report counts the first this many")
    parser.add_argument("--report", action="store_true",
                        help="only rebuild the tables and figures from the attempts already in --out")
    parser.add_argument("--from-logs", action="store_true",
                        help="with --report: the attempts (singulate: the trials) from the MCAP logs (--out/logs), "
                             "not the JSON lines")
    parser.add_argument("--results", help="where the tables and figures to keep go, with the command, commit and "
                                          "seed (default datasets/results/<experiment>, kept in git)")


def _run(args) -> int:
    from replay.reader import LogError
    from workers.experiments.manifest import ProtocolMismatch
    from workers.experiments.results import results_dir
    from workers.experiments.runner import ObjectsFailed, logs_dir

    out = Path(args.out or Path("datasets") / "experiments" / args.experiment)
    results = Path(args.results) if args.results else results_dir(args.experiment)
    try:
        EXPERIMENT_RUNS[args.experiment](args, out, results)
    except ProtocolMismatch as error:
        print(error, file=sys.stderr)
        return 2
    except LogError as error:  # --from-logs on a folder whose logs are missing or unreadable
        print(f"pushlab run {args.experiment}: {error}", file=sys.stderr)
        return 2
    except ObjectsFailed as error:
        for name, text in sorted(error.failures.items()):
            print(f"--- {name} failed:\n{text}", file=sys.stderr)
        print(f"pushlab run: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # Ctrl-C reaches the cells too: each keeps what its recorder wrote
        print(f"pushlab run {args.experiment}: interrupted. The attempts and logs so far are kept in {out}; the same "
              "command resumes where this run stopped", file=sys.stderr)
        return 130
    if args.experiment == "collect-contacts":  # its pushes are data to learn from, not results to keep
        print(f"results in {out}; the contact learner trains on them: pushlab learn contact {logs_dir(out)} --out M")
    else:
        print(f"results in {out}; the tables and figures to keep in {results}")
    return 0


def _hidden_stop(args) -> float | None:
    """The ch. 4 pushes' stop for an object hidden under the hand: none with ``--full-length``."""
    from workers.experiments.collect_contacts import HIDDEN_S

    return None if args.full_length else HIDDEN_S


def _run_explore(args, out: Path, results: Path) -> None:
    from workers.experiments.explore import PRIMITIVES, PROXIES, explore

    explore(args.objects, out, seed=args.seed, cells=args.cells, arms=tuple(args.arms),
            proxies=tuple(args.proxies or PROXIES), primitives=tuple(args.primitives or PRIMITIVES),
            attempts=args.attempts, report_only=args.report, from_logs=args.from_logs, results=results)


def _run_compare_controllers(args, out: Path, results: Path) -> None:
    from workers.experiments.compare_controllers import PROXY, compare_controllers

    proxies = args.proxies or [PROXY]
    if len(proxies) != 1:
        raise SystemExit(f"pushlab run compare-controllers: one proxy drives every controller, got {proxies}")
    compare_controllers(args.objects, out, seed=args.seed, cells=args.cells, trials=args.trials,
                        proxy=proxies[0], report_only=args.report, from_logs=args.from_logs, results=results)


def _run_collect_contacts(args, out: Path, results: Path) -> None:
    from workers.experiments.collect_contacts import collect_contacts

    collect_contacts(args.objects, out, seed=args.seed, cells=args.cells,
                     counts={"straight": args.straight, "rotate": args.rotate}, report_only=args.report,
                     hidden_s=_hidden_stop(args), from_logs=args.from_logs)


def _run_contact_eval(args, out: Path, results: Path) -> None:
    from workers.experiments.contact_eval import contact_eval

    contact_eval(args.objects, out, seed=args.seed, cells=args.cells, pushes=args.pushes, models=Path(args.models),
                 report_only=args.report, results=results, hidden_s=_hidden_stop(args), from_logs=args.from_logs)


def _run_singulate(args, out: Path, results: Path) -> None:
    from workers.experiments.singulation import singulate_experiment

    singulate_experiment(out, sets=args.sets, methods=args.methods, scenes=args.scenes, seed=args.seed,
                         cells=args.cells, report_only=args.report, results=results, from_logs=args.from_logs)


# `pushlab run <experiment>`: each runs (or resumes, or with --report only reports) one experiment into a folder
EXPERIMENT_RUNS = {"explore": _run_explore, "compare-controllers": _run_compare_controllers,
                   "collect-contacts": _run_collect_contacts, "contact-eval": _run_contact_eval,
                   "singulate": _run_singulate}


register_command("run", "the thesis's experiments in the simulator (explore, compare-controllers, collect-contacts, "
                        "contact-eval, singulate)", _run_arguments,
                 _run)


def _singulate_arguments(parser):
    parser.add_argument("--scene", required=True, help="a scene file (YAML or JSON: objects and poses)")
    parser.add_argument("--method", default="guided(4)",
                        help="guided(4) (default), guided(8), rand_icp or fixed")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-pushes", type=int, default=50, help="the push budget")
    parser.add_argument("--wait", type=float, default=120.0, help="seconds to wait for the workers to come up")
    add_bus_arguments(parser)


def _singulate(args) -> int:
    from workers.experiments.scenes import SceneError, load_scene
    from workers.experiments.singulation import METHODS, singulate_scene

    if args.method not in METHODS:
        print(f"pushlab singulate: unknown method {args.method!r}; known: {', '.join(METHODS)}", file=sys.stderr)
        return 2
    try:
        scene = load_scene(Path(args.scene))
    except SceneError as error:
        print(f"pushlab singulate: {error}", file=sys.stderr)
        return 2
    try:
        with open_bus(bus_config_from_args(args), "singulate") as bus:
            trial = singulate_scene(bus, scene, args.method, args.seed, args.max_pushes, args.wait)
    except (RuntimeError, BusError) as error:
        print(f"pushlab singulate: {error}", file=sys.stderr)
        return 1
    return 0 if trial.success else 3


register_command("singulate", "singulate one scene file on running workers (ch. 2; pushlab up --profile sim)",
                 _singulate_arguments, _singulate)


# --- entry point --------------------------------------------------------------------------------------------------------
class _Parser(argparse.ArgumentParser):
    def error(self, message: str):
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``pushlab`` argument parser with every registered sub-command."""
    parser = _Parser(prog="pushlab", description=__doc__.split("\n\n")[0],
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, entry in COMMANDS.items():
        entry.add_arguments(subparsers.add_parser(name, help=entry.help, description=entry.help))
    return parser


def main(argv: list[str] | None = None) -> int:
    """Runs ``pushlab`` with ``argv`` (default sys.argv[1:]); returns the exit code (2 for usage errors)."""
    from workers.base import configure_logging

    parser = build_parser()
    args = parser.parse_args(argv)
    if not args.command:
        parser.print_help(sys.stderr)
        return 2
    configure_logging(args.verbose)
    try:
        return COMMANDS[args.command].run(args)
    except ValueError as error:  # invalid configuration values, named by the loader
        print(f"pushlab {args.command}: {error}", file=sys.stderr)
        return 2
    except BusError as error:
        print(f"pushlab {args.command}: {error}", file=sys.stderr)
        return 1


def console_main() -> None:
    """The ``pushlab`` executable (and ``python -m workers.cli``): `main`, then the end of the process.

    A process that opened a Zenoh session ends without the interpreter's finalization, once its command has closed
    what it opened, its non-daemon threads are joined and its output is flushed. Zenoh's native runtime threads
    outlive every session, and Python 3.11 ends any thread that takes the GIL during finalization with
    ``pthread_exit``: unwound through Rust frames, that aborts the process ("FATAL: exception not rethrown",
    signal 6) after its work is done. The main job's episode client died so once in CI, exit status -6 after a
    successful episode (CPython gh-87135; from 3.14 such threads are parked instead).

    SIGUSR1 prints every Python thread's stack to stderr (`faulthandler`) and the process goes on: ``kill -USR1
    PID`` shows where a hung worker waits (the tests' `stop` helper does so before it kills one).
    """
    from workers.base import reuse_freed_memory

    faulthandler.register(signal.SIGUSR1, all_threads=True)
    reuse_freed_memory()
    code = main()
    zenoh_bus = sys.modules.get("bus.zenoh_bus")
    if zenoh_bus is None or zenoh_bus.sessions_opened() == 0:
        sys.exit(code)
    current = threading.current_thread()
    for thread in threading.enumerate():
        if thread is not current and not thread.daemon:
            thread.join()  # as the interpreter would before finalizing
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    console_main()
