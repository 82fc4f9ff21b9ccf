"""TensorBoard logging of a training run (`tensorboard --logdir DIR`), with tags grouped as CleanRL groups
them.

Points at steps = episodes done, each the means over the episodes since the one before (`PointSchedule`):
every `log_every` episodes, more often in a short run so that every curve has at least `MIN_POINTS` points (a
200-episode run: one every 2 episodes), and early ones at episodes 1, 2, 4, 8, ... below the interval.

- `episode/reward`, `episode/length`, `episode/epsilon`, `episode/<component>` for each reward component the
  domain defines, `episode/<component>s`, the steps it was paid on (correct answers, imitations, ...), and
  `episode/<component>_rate`, the share of steps it was paid on (the imitation rate);
- `subtask/<name>/td_error`, `/q`, `/loss` (means over that subtask's updates), `/updates` (per episode) and
  `/updates_per_second`;
- `perf/episodes_per_second`, `perf/steps_per_second`, `perf/updates_per_second`.

The configuration is written once, as text. Events are written in TensorBoard's record format (TFRecord:
length, masked CRC-32C of it, data, masked CRC-32C of that; no torch needed) in the training thread, with the
`crc32c` package's C checksum (TensorBoard's own writer computes it in pure Python, hundreds of times slower).
A point's event is serialised by `scalar_event` with each tag's bytes built once, a fraction of protobuf's
cost, so that a short run's point every 2 episodes stays cheap; TensorBoard's `EventFileWriter`, which hands
each event to a background thread, costs training more than writing in place. `scripts/bench.py` measures what
logging costs. A resumed run starts its file with
TensorBoard's purge marker at the checkpoint's step, so that the points logged after it by the killed run are
hidden rather than shown twice.
"""

from __future__ import annotations

import math
import os
import socket
import struct
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import crc32c
from tensorboard.compat.proto.event_pb2 import Event, SessionLog
from tensorboard.compat.proto.summary_pb2 import Summary, SummaryMetadata
from tensorboard.compat.proto.tensor_pb2 import TensorProto
from tensorboard.compat.proto.tensor_shape_pb2 import TensorShapeProto
from tensorboard.plugins.text.plugin_data_pb2 import TextPluginData

from hmarl.executor import EpisodeStats
from hmarl.runs.directory import count_column

MIN_POINTS = 100
"""The fewest points a curve gets in a run of at least that many episodes."""


@dataclass(frozen=True)
class PointSchedule:
    """At which episodes a run writes a point: every `interval` episodes, and at 1, 2, 4, ... below it."""

    interval: int

    @classmethod
    def of(cls, *, log_every: int, episodes: int | None) -> PointSchedule:
        """Every `log_every` episodes, or often enough for `MIN_POINTS` points over `episodes` planned."""
        if episodes is None:
            return cls(log_every)
        return cls(max(1, min(log_every, episodes // MIN_POINTS)))

    def __contains__(self, done: int) -> bool:
        if done % self.interval == 0:
            return True
        return done < self.interval and done & (done - 1) == 0


def _masked_crc(data: bytes) -> int:
    """TFRecord's masked CRC-32C."""
    value = crc32c.crc32c(data)
    return (((value >> 15) | (value << 17)) + 0xA282EAD8) & 0xFFFFFFFF


def write_record(stream: BinaryIO, data: bytes) -> None:
    """One TFRecord: the length, its masked CRC, the data, its masked CRC."""
    header = struct.pack("<Q", len(data))
    stream.write(
        header + struct.pack("<I", _masked_crc(header)) + data + struct.pack("<I", _masked_crc(data))
    )


def _value_head(tag: str, known: dict[str, bytes]) -> bytes:
    """A `Summary.Value{tag, simple_value}`'s bytes up to its float: the value's field key and length, the
    tag; kept in `known`, by tag."""
    found = known.get(tag)
    if found is not None:
        return found
    name = tag.encode("utf-8")
    # tag (field 1, bytes), simple_value (field 2, float)
    inner = b"\x0a" + _varint(len(name)) + name + b"\x15"
    found = known[tag] = b"\x0a" + _varint(len(inner) + 4) + inner  # Summary.value (field 1, message)
    return found


def _varint(number: int) -> bytes:
    out = bytearray()
    while number > 0x7F:
        out.append((number & 0x7F) | 0x80)
        number >>= 7
    out.append(number)
    return bytes(out)


def _float32(value: float) -> bytes:
    try:
        return struct.pack("<f", value)
    except OverflowError:  # beyond float32: infinity, as protobuf stores it
        return struct.pack("<f", math.copysign(math.inf, value))


def scalar_event(
    wall_time: float, step: int, values: Mapping[str, float], heads: dict[str, bytes] | None = None
) -> bytes:
    """`Event(wall_time, step, summary=Summary(value=[Summary.Value(tag, simple_value), ...]))` serialised,
    the same bytes as protobuf's (a test checks), in a quarter of the time: each tag's bytes are built once,
    and kept in the caller's `heads`."""
    known = {} if heads is None else heads
    summary = b"".join(_value_head(tag, known) + _float32(float(value)) for tag, value in values.items())
    event = b"\x09" + struct.pack("<d", wall_time)  # wall_time (field 1, double)
    if step:
        event += b"\x10" + _varint(step)  # step (field 2, varint; protobuf leaves out a 0)
    return event + b"\x2a" + _varint(len(summary)) + summary  # summary (field 5, message)


class Monitor:
    """A run's TensorBoard event file, with aggregated points (see the module docstring).

    Args:
        directory: where the event file goes (the run directory).
        log_every: the most episodes aggregated into one point.
        episodes: the episodes the run plans (a short run gets points more often); None: every `log_every`.
        purge_from: for a resumed run, the step from which earlier files' points are hidden.
    """

    def __init__(
        self, directory: Path, *, log_every: int, episodes: int | None = None, purge_from: int | None = None
    ) -> None:
        self.schedule = PointSchedule.of(log_every=log_every, episodes=episodes)
        self._heads: dict[str, bytes] = {}
        """Each tag's bytes in an event, built once (`scalar_event`)."""
        directory.mkdir(parents=True, exist_ok=True)
        name = f"events.out.tfevents.{time.time():010.0f}.{socket.gethostname()}.{os.getpid()}.{id(self)}"
        self._file = (directory / name).open("wb")
        self._add(Event(wall_time=time.time(), file_version="brain.Event:2"))
        if purge_from is not None:
            self._add(Event(step=purge_from, session_log=SessionLog(status=SessionLog.START)))
        self._start()

    def _add(self, event: Event) -> None:
        write_record(self._file, event.SerializeToString())

    def _start(self) -> None:
        self._episodes = self._steps = 0
        self._totals = [0.0, 0.0, 0.0]  # reward, length, epsilon
        self._parts: dict[str, list[float]] = {}  # component -> [sum, steps paid]
        # name -> [updates, td sum, q sum, losses, loss sum]; a subtask seen once keeps its curve of updates,
        # 0 in a point where it made none
        self._subtasks: dict[str, list[float]] = {name: [0.0] * 5 for name in getattr(self, "_subtasks", ())}
        self._since = time.perf_counter()

    def text(self, tag: str, text: str, *, step: int = 0) -> None:
        metadata = SummaryMetadata(
            plugin_data=SummaryMetadata.PluginData(
                plugin_name="text", content=TextPluginData(version=0).SerializeToString()
            )
        )
        tensor = TensorProto(
            dtype="DT_STRING",
            string_val=[text.encode("utf-8")],
            tensor_shape=TensorShapeProto(dim=[TensorShapeProto.Dim(size=1)]),
        )
        value = Summary.Value(tag=f"{tag}/text_summary", metadata=metadata, tensor=tensor)
        self._add(Event(wall_time=time.time(), step=step, summary=Summary(value=[value])))

    def episode(self, done: int, stats: EpisodeStats, epsilon: float) -> None:
        """Add one finished episode; `done` counts the episodes finished so far, this one included."""
        self._episodes += 1
        self._steps += stats.steps
        totals = self._totals
        totals[0] += stats.reward
        totals[1] += stats.steps
        totals[2] += epsilon
        parts, counts = self._parts, stats.counts
        for name, value in stats.components.items():
            part = parts.get(name)
            if part is None:
                part = parts[name] = [0.0, 0.0]
            part[0] += value
            part[1] += counts.get(name, 0)
        subtasks = self._subtasks
        for name, update in stats.measured:  # one pass over the updates, not the per-subtask summaries
            sums = subtasks.get(name)
            if sums is None:
                sums = subtasks[name] = [0.0, 0.0, 0.0, 0.0, 0.0]
            sums[0] += 1
            sums[1] += update.td_error
            sums[2] += update.q
            if update.loss is not None:
                sums[3] += 1
                sums[4] += update.loss
        if done in self.schedule:
            self.point(done)

    def point(self, step: int) -> None:
        """Write the means of the episodes added since the last point (nothing if there were none)."""
        if not self._episodes:
            return
        seconds = max(time.perf_counter() - self._since, 1e-9)
        episodes = self._episodes
        reward, length, epsilon = (total / episodes for total in self._totals)
        values = {"episode/reward": reward, "episode/length": length, "episode/epsilon": epsilon}
        for name, (paid, steps) in self._parts.items():
            values[f"episode/{name}"] = paid / episodes
            values[f"episode/{count_column(name)}"] = steps / episodes
            values[f"episode/{name}_rate"] = steps / max(self._steps, 1)
        updates = 0.0
        for name, (count, td, q, losses, loss) in self._subtasks.items():
            updates += count
            values[f"subtask/{name}/updates"] = count / self._episodes
            values[f"subtask/{name}/updates_per_second"] = count / seconds
            if count:
                values[f"subtask/{name}/td_error"] = td / count
                values[f"subtask/{name}/q"] = q / count
            if losses:
                values[f"subtask/{name}/loss"] = loss / losses
        values["perf/episodes_per_second"] = self._episodes / seconds
        values["perf/steps_per_second"] = self._steps / seconds
        values["perf/updates_per_second"] = updates / seconds
        self.scalars(values, step)
        self._start()

    def scalars(self, values: Mapping[str, float], step: int) -> None:
        write_record(self._file, scalar_event(time.time(), step, values, self._heads))

    def flush(self) -> None:
        self._file.flush()

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()
