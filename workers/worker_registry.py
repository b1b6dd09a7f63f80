"""The registry of workers: every worker process pushlab runs, by name, from which the CLI's worker commands, the
conformance suite and the experiments' in-process cell are all built.

A worker package declares its workers in its ``__init__`` as ``WORKERS = (WorkerEntry(...), ...)``; the registry
finds every package of `workers` that does, so adding a worker is adding its package. An entry names its classes
as ``"module:attribute"`` strings, imported only when the worker is made, so listing the workers (``pushlab
--help``) imports no simulator.

Config precedence is `workers.base.load_config`'s: defaults, a file, ``PUSHLAB_<CONFIG_NAME>_<FIELD>``
environment variables, then the command's flags.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import msgspec


@dataclass(frozen=True)
class Flag:
    """A command-line flag of a worker's command that sets one config field.

    Attributes:
        flag: The option (``--seed``), or a positional argument's name (no leading dash).
        field: The config field it sets (also the argparse ``dest``).
        options: argparse's keyword arguments (``type``, ``help``, ``nargs``, ``action``, ``choices``).
        value: Maps the parsed value to the field's (None: as parsed); a None result leaves the field alone.
    """

    flag: str
    field: str
    options: Mapping[str, Any] = field(default_factory=dict)
    value: Callable[[Any], Any] | None = None


@dataclass(frozen=True)
class WorkerEntry:
    """One worker.

    Attributes:
        name: The worker's name (``sim``): its health-check and header source name.
        command: Its ``pushlab`` sub-command (often the name).
        help: One line for ``pushlab --help``.
        worker: ``"module:Class"`` of the worker.
        config: ``"module:Class"`` of its config (a msgspec Struct with defaults for every field).
        config_name: The config's section: ``PUSHLAB_<CONFIG_NAME>_<FIELD>`` environment variables.
        flags: Extra flags of its command (every command also takes ``--config`` and the bus flags).
    """

    name: str
    command: str
    help: str
    worker: str
    config: str
    config_name: str
    flags: tuple[Flag, ...] = ()

    def worker_class(self) -> type:
        return _resolve(self.worker)

    def config_class(self) -> type[msgspec.Struct]:
        return _resolve(self.config)

    def load_config(self, *, file: str | None = None, environ: Mapping[str, str] | None = None,
                    overrides: Mapping[str, Any] | None = None) -> msgspec.Struct:
        """The resolved config (defaults, ``file``, environment, ``overrides``); ValueError names a bad field."""
        from workers.base import load_config

        return load_config(self.config_class(), self.config_name, file=file, environ=environ,
                           overrides=dict(overrides or {}))

    def make(self, config: msgspec.Struct | None = None, **fields: Any):
        """A new worker with ``config``, or with its config's defaults and ``fields``."""
        if config is None:
            config = self.config_class()(**fields)
        elif fields:
            raise TypeError("give a config or its fields, not both")
        return self.worker_class()(config)

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """``--config``, the entry's flags (the bus flags are the CLI's)."""
        parser.add_argument("--config", help=f"{self.config_name} config file (YAML or JSON)")
        for flag in self.flags:
            if flag.flag.startswith("-"):
                parser.add_argument(flag.flag, dest=flag.field, **dict(flag.options))
            else:  # a positional argument: named by its field
                parser.add_argument(flag.field, metavar=flag.flag.upper(), **dict(flag.options))

    def overrides(self, args: argparse.Namespace) -> dict[str, Any]:
        """The config fields the parsed flags set."""
        values = {}
        for flag in self.flags:
            parsed = getattr(args, flag.field, None)
            values[flag.field] = flag.value(parsed) if flag.value is not None else parsed
        return values


def _resolve(target: str):
    module, _, attribute = target.partition(":")
    return getattr(importlib.import_module(module), attribute)


_WORKERS: dict[str, WorkerEntry] = {}


def _load() -> dict[str, WorkerEntry]:
    if not _WORKERS:
        import workers

        for module in pkgutil.iter_modules(workers.__path__):
            if not module.ispkg:
                continue
            for entry in getattr(importlib.import_module(f"workers.{module.name}"), "WORKERS", ()):
                if entry.name in _WORKERS:
                    raise ValueError(f"a worker named {entry.name!r} is declared twice")
                _WORKERS[entry.name] = entry
    return _WORKERS


def worker_names() -> list[str]:
    """Every registered worker's name, sorted."""
    return sorted(_load())


def worker_entries() -> list[WorkerEntry]:
    """Every registered worker, by name."""
    return [_load()[name] for name in worker_names()]


def worker_entry(name: str) -> WorkerEntry:
    """The worker registered as ``name``.

    Raises:
        ValueError: no such worker (the message lists the known ones).
    """
    try:
        return _load()[name]
    except KeyError:
        raise ValueError(f"unknown worker {name!r}; known: {', '.join(worker_names())}") from None


def make_worker(name: str, config: msgspec.Struct | None = None, **fields: Any):
    """A new worker of the registered ``name`` (see `WorkerEntry.make`)."""
    return worker_entry(name).make(config, **fields)


__all__ = ["Flag", "WorkerEntry", "make_worker", "worker_entries", "worker_entry", "worker_names"]
