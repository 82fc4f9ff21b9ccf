"""The event writer against TensorBoard's own: the same bytes as protobuf's serialisation, the same records as
TensorBoard's writer (whose pure-Python checksum it replaces), read back by TensorBoard."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
from tensorboard.compat.proto.event_pb2 import Event
from tensorboard.compat.proto.summary_pb2 import Summary
from tensorboard.summary.writer.record_writer import RecordWriter

from hmarl.runs.monitor import scalar_event, write_record


@pytest.mark.parametrize("seed", range(5))
def test_a_scalar_event_is_protobufs_serialisation(seed: int) -> None:
    rng = np.random.default_rng(seed)
    count = int(rng.integers(1, 60))
    tags = [f"subtask/{'x' * int(rng.integers(1, 200))}/q{i}" for i in range(count)]
    values = {tag: float(rng.normal(scale=10.0 ** rng.integers(-3, 6))) for tag in tags}
    values[tags[0]] = 0.0
    for step in (0, 1, 127, 128, int(rng.integers(2**40))):
        wall = float(rng.random() * 2e9)
        expected = Event(
            wall_time=wall,
            step=step,
            summary=Summary(value=[Summary.Value(tag=t, simple_value=v) for t, v in values.items()]),
        )
        assert scalar_event(wall, step, values) == expected.SerializeToString()


def test_a_value_beyond_float32_is_stored_as_protobuf_stores_it() -> None:
    event = Event()
    event.ParseFromString(scalar_event(1.0, 3, {"a": 1e300, "b": -1e300}))
    assert [v.simple_value for v in event.summary.value] == [math.inf, -math.inf]


def test_records_are_tensorboards() -> None:
    data = scalar_event(5.0, 9, {"episode/reward": 1.5})
    ours, theirs = io.BytesIO(), io.BytesIO()
    write_record(ours, data)
    RecordWriter(theirs).write(data)
    assert ours.getvalue() == theirs.getvalue()
