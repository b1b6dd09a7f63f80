"""The bus's errors survive pickling whole (a multiprocessing pool that cannot rebuild one hangs)."""

import pickle

import pytest

from bus.errors import DecodeError, QueryError, QueryFailed, QueryTimeout


@pytest.mark.parametrize("error, fields", [
    (DecodeError("pushlab/c/sim/clock", "Clock", "missing field tick"), ("key", "type_name", "reason")),
    (QueryError("pushlab/c/sim/spawn", "no reply"), ("key", "reason")),
    (QueryTimeout("pushlab/c/sim/spawn", "no reply within 2 s"), ("key", "reason")),
    (QueryFailed("pushlab/c/sim/set_pose", "bad_request", "(0.375, -0.144) is not on the table"),
     ("key", "code", "reason")),
])
def test_a_bus_error_pickles_with_its_fields(error, fields):
    copy = pickle.loads(pickle.dumps(error))
    assert type(copy) is type(error) and str(copy) == str(error)
    assert all(getattr(copy, field) == getattr(error, field) for field in fields)
