"""A run folder's protocol (``<out>/run.json``): what every trial in the folder depends on beyond its own index,
written by the folder's first run and checked by every later one that runs trials (a resume; a report with
``--report`` runs none, so adds none), so that one folder never holds trials of two protocols.

An experiment resumes by skipping the trials already in its folder (`workers.experiments.runner`). Options that only
say how many trials to run (objects, trials, pushes, attempts, scenes, combinations, cells) may grow or shrink
between runs: the trials they add are of the same protocol. Options that change what a trial is may not: the
seed every trial's draws derive from, the experiment itself, and each experiment's own (the hidden-object stop of
the ch. 4 pushes, the contact models that contact-eval's learned pushes ask, the proxy that drives every controller
in compare-controllers). A run that asks another value of any of them stops before it runs anything,
`ProtocolMismatch`, naming each field with the folder's value and its own; nothing in the folder changes.

The file is JSON: ``version``, ``experiment``, ``protocol`` (field -> value) and, for the record, the commit and
time of the run that wrote it (later runs at other commits are recorded in their trials, each of which names its
commit). A folder from before the manifest has none: its first run under it writes the run's own protocol (the
ch. 4 pushes also name their hidden-object stop in every record, `collect_contacts.check_hidden_stop`, which holds
for such folders too).
"""

from __future__ import annotations

import hashlib
import json
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Mapping

from workers.recorder.worker import git_commit

MANIFEST_NAME = "run.json"
VERSION = 1


class ProtocolMismatch(ValueError):
    """The trials already in a folder ran under another protocol than the one a run asks for, or the folder's
    manifest cannot be read."""


def manifest_path(out: Path) -> Path:
    return Path(out) / MANIFEST_NAME


def files_digest(folder: Path) -> str:
    """The SHA-256 over the relative paths and contents of every file under ``folder`` (in sorted order; that of no
    files when it does not exist): what a protocol names for a set of model files, which the same path may hold
    different versions of."""
    digest = hashlib.sha256()
    for path in sorted(p for p in Path(folder).rglob("*") if p.is_file()):
        digest.update(path.relative_to(folder).as_posix().encode() + b"\0")
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


def check_protocol(out: Path, experiment: str, protocol: Mapping[str, Any]) -> None:
    """Writes ``out``'s manifest on its first run; on a later one, refuses a run whose ``experiment`` (its name in
    ``pushlab run``) or ``protocol`` (field -> JSON value) differs from the manifest's.

    Raises:
        ProtocolMismatch: the folder holds another experiment, another value of a protocol field, a field that only
            one of the two names, or a manifest that is not valid JSON of this version; the message names each
            difference, and the folder is left as it was.
    """
    command, path = f"pushlab run {experiment}", manifest_path(out)
    wanted = json.loads(json.dumps(dict(protocol)))  # tuples as lists, as the file will hold them
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        record = {"version": VERSION, "experiment": experiment, "protocol": wanted,
                  "commit": git_commit(Path(__file__).resolve().parent),
                  "written": datetime.now(timezone.utc).isoformat(timespec="seconds")}
        partial = path.with_suffix(".json.partial")
        partial.write_text(json.dumps(record, indent=2) + "\n")
        partial.replace(path)  # whole or not at all
        return
    try:
        record = json.loads(path.read_text())
        held, their = record["experiment"], record["protocol"]
        if record["version"] != VERSION or not isinstance(their, dict):
            raise ValueError(f"version {record['version']!r}, this code reads {VERSION}")
    except (ValueError, KeyError, TypeError) as error:
        raise ProtocolMismatch(f"{command}: cannot read this folder's protocol, {path} ({error}); nothing was run. "
                               "Use another --out, or mend or remove the file") from error
    if held != experiment:
        raise ProtocolMismatch(f"{command}: this folder holds a {held} run ({path}); nothing was run. Use another "
                               "--out")
    differences = [f"{field} {_words(their.get(field, _UNNAMED))} there, {_words(wanted.get(field, _UNNAMED))} here"
                   for field in sorted(set(their) | set(wanted))
                   if their.get(field, _UNNAMED) != wanted.get(field, _UNNAMED)]
    if differences:
        raise ProtocolMismatch(f"{command}: this folder's trials ran under another protocol ({path}): "
                               f"{'; '.join(differences)}. Nothing was run. Use another --out, or the options they "
                               "ran with")


_UNNAMED = object()  # a field one side does not name (not the same as one it names as null)


def _words(value: Any) -> str:
    return "(not named)" if value is _UNNAMED else json.dumps(value)
