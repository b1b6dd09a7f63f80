"""The bus's errors cross a process boundary whole: a multiprocessing pool passes a worker's exception to the parent
with its pickler, and one it cannot rebuild hangs the pool."""

from multiprocessing.reduction import ForkingPickler

import pytest

from bus.errors import DecodeError, QueryError, QueryFailed, QueryTimeout


@pytest.mark.parametrize("error, fields", [
    (DecodeError("pushlab/c/sim/clock", "Clock", "missing field tick"), ("key", "type_name", "reason")),
    (QueryError("pushlab/c/sim/spawn", "no reply"), ("key", "reason")),
    (QueryTimeout("pushlab/c/sim/spawn", "no reply within 2 s"), ("key", "reason")),
    (QueryFailed("pushlab/c/sim/set_pose", "bad_request", "(0.375, -0.144) is not on the table"),
     ("key", "code", "reason")),
])
def test_a_bus_error_reaches_another_process_with_its_fields(error, fields):
    copy = ForkingPickler.loads(ForkingPickler.dumps(error))
    assert type(copy) is type(error) and str(copy) == str(error)
    assert all(getattr(copy, field) == getattr(error, field) for field in fields)
