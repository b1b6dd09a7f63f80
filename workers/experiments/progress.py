"""The progress of a running experiment, read from its attempt files: whatever process or cell wrote them, a trial
counts once its last attempt is on disk, so what is shown is what a crash would keep.

On a terminal a tqdm bar shows trials done and total (those finished by an earlier run included), the rate, the ETA,
the attempts and the successes so far as tracked (the behaviour's own verdict) and in truth (the true final error
within the experiment's epsilon). Elsewhere (a log file, CI) one line with the same figures is written every
``log_every_s`` and at the end.
"""

from __future__ import annotations

import sys
import threading
import time
from collections import defaultdict
from pathlib import Path
from typing import Callable, TextIO

from tqdm import tqdm

from workers.experiments.runner import read_attempts


class ExperimentProgress:
    """Polls ``out``'s attempt files while an experiment runs (a context manager).

    Args:
        out: The experiment's folder.
        total_trials: Trials the run will have done when it ends.
        trial_of: The trial an attempt row belongs to (a hashable key), or None for a row the folder holds from
            another run (another object, a trial past this run's count): such rows are not counted.
        trial_finished: Whether a trial's attempt rows (in order) are all it will get.
        epsilon_m: The success tolerance, for successes in truth.
        stream: Where the bar or the lines go.
    """

    def __init__(self, out: Path, total_trials: int, trial_of: Callable[[dict], tuple],
                 trial_finished: Callable[[list[dict]], bool], epsilon_m: float, stream: TextIO | None = None,
                 interval_s: float = 2.0, log_every_s: float = 60.0) -> None:
        self.out, self.total = Path(out), total_trials
        self.trial_of, self.trial_finished, self.epsilon_m = trial_of, trial_finished, epsilon_m
        self.stream = stream or sys.stderr
        self.interval_s, self.log_every_s = interval_s, log_every_s
        self.interactive = bool(getattr(self.stream, "isatty", lambda: False)())
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._bar: tqdm | None = None
        self._started = time.monotonic()
        self._done_at_start: int | None = None

    def counts(self) -> dict:
        """Trials finished, attempts, successes as tracked and in truth, from the files now."""
        trials = defaultdict(list)
        rows = []
        for row in read_attempts(self.out):
            trial = self.trial_of(row)
            if trial is not None:
                trials[trial].append(row)
                rows.append(row)
        return {"trials": sum(self.trial_finished(members) for members in trials.values()), "attempts": len(rows),
                "tracked_successes": sum(row["outcome"] == "success" for row in rows),
                "true_successes": sum(row["true_error_m"] <= self.epsilon_m for row in rows
                                      if row["tracked_error_m"] is not None)}

    def line(self, counts: dict) -> str:
        """The figures as one line of text (also the bar's postfix)."""
        return (f"{counts['attempts']} attempts, successes {counts['tracked_successes']} as tracked / "
                f"{counts['true_successes']} in truth (within {self.epsilon_m * 100:g} cm)")

    def _update(self) -> dict:
        counts = self.counts()
        if self._done_at_start is None:
            self._done_at_start = counts["trials"]
        if self._bar is not None:
            self._bar.set_postfix_str(self.line(counts), refresh=False)
            self._bar.update(counts["trials"] - self._bar.n)  # (and refreshes)
        return counts

    def _log_line(self, counts: dict) -> None:
        elapsed = time.monotonic() - self._started
        new = counts["trials"] - (self._done_at_start or 0)
        rate = new / elapsed * 3600.0 if elapsed > 0 else 0.0
        remaining = self.total - counts["trials"]
        eta = f"{remaining / rate:.1f} h" if rate > 0 else "unknown"
        self.stream.write(f"progress: {counts['trials']}/{self.total} trials, {rate:.0f} trials/h, ETA {eta}, "
                          f"{self.line(counts)}\n")
        self.stream.flush()

    def _watch(self) -> None:
        last_line = time.monotonic()
        while not self._stop.wait(self.interval_s):
            counts = self._update()
            if not self.interactive and time.monotonic() - last_line >= self.log_every_s:
                self._log_line(counts)
                last_line = time.monotonic()

    def __enter__(self) -> "ExperimentProgress":
        if self.interactive:
            done = self.counts()["trials"]
            self._bar = tqdm(total=self.total, initial=done, unit="trial", file=self.stream, dynamic_ncols=True)
        self._update()
        self._thread = threading.Thread(target=self._watch, name="experiment-progress", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        counts = self._update()
        if self._bar is not None:
            self._bar.close()
        else:
            self._log_line(counts)


def iterate(items: list, unit: str, stream: TextIO | None = None, log_every_s: float = 60.0):
    """``items``, one by one, with a tqdm bar on a terminal, and elsewhere a line (done, total, ETA) after an item
    when ``log_every_s`` has passed since the last line, and after the last item."""
    stream = stream or sys.stderr
    if getattr(stream, "isatty", lambda: False)():
        yield from tqdm(items, unit=unit, file=stream, dynamic_ncols=True)
        return
    started = last = time.monotonic()
    for done, item in enumerate(items, start=1):
        yield item
        now = time.monotonic()
        if now - last >= log_every_s or done == len(items):
            eta = (now - started) / done * (len(items) - done)
            stream.write(f"progress: {done}/{len(items)} {unit}s, ETA {eta / 60:.1f} min\n")
            stream.flush()
            last = now
