"""TensorBoard logging of a training run (`tensorboard --logdir DIR`), with tags grouped as CleanRL groups them.

Every `log_every` episodes one point, at step = episodes done, of the means over those episodes:

- `episode/reward`, `episode/length`, `episode/epsilon`, `episode/<component>` for each reward component the
  domain defines, `episode/<component>s`, the steps it was paid on (correct answers, imitations, ...), and
  `episode/<component>_rate`, the share of steps it was paid on (the imitation rate);
- `subtask/<name>/td_error`, `/q`, `/loss` (means over that subtask's updates), `/updates` (per episode) and
  `/updates_per_second`;
- `perf/episodes_per_second`, `perf/steps_per_second`, `perf/updates_per_second`.

The configuration is written once, as text. Writing a point per episode would cost a table-learning run more
than its learning (an event costs some 150 us, mostly TensorBoard's pure-Python checksum; an episode of table
learning ~1 ms), so points aggregate; `scripts/bench.py` measures what logging costs.
Events are written with TensorBoard's record format (no torch needed), in the training thread: TensorBoard's own
`EventFileWriter` hands each event to a background thread, which cost tabular training 3.5 % against 1.4 % for
writing in place. A resumed run starts its file with TensorBoard's purge marker at the checkpoint's step, so
that the points logged after it by the killed run are hidden rather than shown twice.
"""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Mapping
from pathlib import Path

from tensorboard.compat.proto.event_pb2 import Event, SessionLog
from tensorboard.compat.proto.summary_pb2 import Summary, SummaryMetadata
from tensorboard.compat.proto.tensor_pb2 import TensorProto
from tensorboard.compat.proto.tensor_shape_pb2 import TensorShapeProto
from tensorboard.plugins.text.plugin_data_pb2 import TextPluginData
from tensorboard.summary.writer.record_writer import RecordWriter

from hmarl.executor import EpisodeStats
from hmarl.runs import count_column


class Monitor:
    """A run's TensorBoard event file, with aggregated points (see the module docstring).

    Args:
        directory: where the event file goes (the run directory).
        log_every: episodes per point.
        purge_from: for a resumed run, the step from which earlier files' points are hidden.
    """

    def __init__(self, directory: Path, *, log_every: int, purge_from: int | None = None) -> None:
        self.log_every = log_every
        directory.mkdir(parents=True, exist_ok=True)
        name = f"events.out.tfevents.{time.time():010.0f}.{socket.gethostname()}.{os.getpid()}.{id(self)}"
        self._file = (directory / name).open("wb")
        self._writer = RecordWriter(self._file)
        self._add(Event(wall_time=time.time(), file_version="brain.Event:2"))
        if purge_from is not None:
            self._add(Event(step=purge_from, session_log=SessionLog(status=SessionLog.START)))
        self._start()

    def _add(self, event: Event) -> None:
        self._writer.write(event.SerializeToString())

    def _start(self) -> None:
        self._episodes = self._steps = 0
        self._totals = [0.0, 0.0, 0.0]  # reward, length, epsilon
        self._parts: dict[str, list[float]] = {}  # component -> [sum, steps paid]
        self._subtasks: dict[str, list[float]] = {}  # name -> [updates, td sum, q sum, losses, loss sum]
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
        for name, learnt in stats.learning.items():
            sums = subtasks.get(name)
            if sums is None:
                sums = subtasks[name] = [0.0, 0.0, 0.0, 0.0, 0.0]
            updates = learnt.updates
            sums[0] += updates
            sums[1] += learnt.td_error * updates
            sums[2] += learnt.q * updates
            if learnt.loss is not None:
                sums[3] += updates
                sums[4] += learnt.loss * updates
        if self._episodes >= self.log_every:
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
        summary = Summary(value=[Summary.Value(tag=tag, simple_value=float(v)) for tag, v in values.items()])
        self._add(Event(wall_time=time.time(), step=step, summary=summary))

    def flush(self) -> None:
        self._file.flush()

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()
