"""`reuse_freed_memory`: a process that passes multi-megabyte frames through its buffers reuses freed memory instead
of having each new buffer page-faulted in (the recorder wrote 1.5 MiB frames 2.8 times faster with it)."""

from __future__ import annotations

import subprocess
import sys

PAGE_FAULTS_OF_FRAME_BUFFERS = """
import resource, sys
import workers.base
if sys.argv[1] == "reused":
    workers.base.reuse_freed_memory()
faults = lambda: resource.getrusage(resource.RUSAGE_SELF).ru_minflt
def one_frame(i):  # a 2 MiB payload and what a writer makes of it (its chunk, a copy, the compressed copy)
    buffers = [bytes([i]) * (2 * 2**20) for _ in range(4)]
    del buffers
for i in range(5):  # the first buffers are new memory either way
    one_frame(i)
before = faults()
for i in range(50):
    one_frame(i)
print(faults() - before)
"""


def _page_faults(setting: str) -> int:
    done = subprocess.run([sys.executable, "-c", PAGE_FAULTS_OF_FRAME_BUFFERS, setting], capture_output=True,
                          text=True, timeout=60, check=True)
    return int(done.stdout.strip())


def test_frame_sized_buffers_are_reused_not_faulted_in_again():
    default, reused = _page_faults("default"), _page_faults("reused")
    assert default >= 50 * 512  # each frame's 8 MiB (2048 pages of 4 KiB) faulted in again, a quarter at least
    assert reused <= default / 20
