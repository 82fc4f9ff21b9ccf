"""An online condition's learner: one learner for every participant of the condition, learning from each of
their inputs in the order they are committed.

Its updates are serialised (`lock`: a request of the condition rebuilds its game, learns, decides and commits
while holding it), so the order of commits is the order of learning. It is kept as a run directory,
`DIR/config.yaml`, `run.json` and the learner's file, so that `hmarl evaluate DIR` and `hmarl play DIR` work
on it, with a checkpoint (`DIR/checkpoints/`, the format of a training run's) every `every` inputs and when
the server stops; the checkpoint names the last exchange it holds.

After a restart the learner loads the latest checkpoint and replays, in the order committed, every exchange of
the condition since: each game is rebuilt up to that input, the learner learns from the step it completed and
decides again, and its decisions must be the ones stored (else the store and the checkpoint do not belong
together, and it says so). The learner comes out bit for bit as one never stopped, the tabular and the neural
one (tested, tensor for tensor, replay buffers, optimisers and their generators included); for the neural one
this holds on one machine and torch build, whose CPU kernels are deterministic, not across builds.

Writing a checkpoint is off the request path: under the lock a request only takes a snapshot of the learner's
state (`state_dict`, a copy, about 11 ms for the short Quiz's table), which a writer thread of its own then
writes, snapshots in the order taken. The periodic checkpoints are the checkpoint file alone (about 15 ms);
the run directory's config, run info and learner file (about 110 ms of Python, which would hold the
interpreter's lock from every request) are written with the checkpoint at the start, at a withdrawal and at
the stop, through a shadow learner that loads the snapshot. Between those, the run directory's learner is the
one of the last of them, and the latest checkpoint holds the learner as it is.
"""

from __future__ import annotations

import copy
import queue
import threading
from pathlib import Path
from typing import Any

from hmarl.errors import ConfigError
from hmarl.play.session import save_run
from hmarl.runs import checkpoints
from hmarl.runs.evaluation import load_run
from hmarl.seeding import fixed
from hmarl.serve.game import Input, Robot
from hmarl.serve.store import Store


class Online:
    """The learner of the online condition `condition` (see the module docstring), its run directory `run`."""

    def __init__(self, condition: str, robot: Robot, run: Path, *, source: Path, every: int = 20) -> None:
        self.condition, self.robot, self.run, self.source, self.every = condition, robot, run, source, every
        self.lock = threading.Lock()
        self.rng = fixed("ties")
        """Its exploration generator: it plays greedily, as `hmarl play --learn` does, but the generator is
        saved and restored with it."""
        self.last = 0
        """The id of the last exchange it has learnt from."""
        self.learnt = 0
        """Inputs learnt from, over every restart."""
        self._shadow: Any = None
        """The learner the run directory's file is written from (loaded at its first whole write)."""
        self._snapshots: queue.Queue[dict[str, Any] | None] = queue.Queue()
        self._writing = threading.Lock()
        self._writer = threading.Thread(
            target=self._write_in_turn, name=f"checkpoints {condition}", daemon=True
        )
        self._writer.start()

    def resume(self, store: Store) -> int:
        """Load the last checkpoint, if any, and replay every exchange of the condition committed after it;
        the number replayed."""
        found = checkpoints.latest(self.run)
        if found is not None:
            payload = checkpoints.read(found)
            try:
                self.robot.learner.load_state_dict(payload["learner"])
            except ValueError as error:
                raise ConfigError(str(found), "learner", str(error)) from None
            self.rng.bit_generator.state = payload["executor_rng"]
            self.last, self.learnt = int(payload["last_exchange"]), int(payload["episode"])
        replayed = 0
        records: dict[int, tuple[Any, list[Any], list[Any]]] = {}  # each game's, read once
        for exchange in store.exchanges_under(self.condition, after=self.last):
            if exchange.game_id not in records:
                records[exchange.game_id] = (
                    store.game(exchange.game_id),
                    store.exchanges(exchange.game_id),
                    store.moves(exchange.game_id),
                )
            game, exchanges, moves = records[exchange.game_id]
            inputs = [Input(e.text, e.gesture) for e in exchanges if e.seq <= exchange.seq]
            before = [tuple(d) for m in moves if m.seq < exchange.seq for d in m.decisions]
            played = self.robot.play(game.seed, before, inputs, learn=True, rng=self.rng)
            stored = [tuple(d) for m in moves if m.seq == exchange.seq for d in m.decisions]
            if [tuple(d) for d in played.decisions[len(before) :]] != stored:
                raise ConfigError(
                    str(self.run),
                    "checkpoints",
                    f"replaying exchange {exchange.id} of the store decides otherwise than the store says it "
                    "did: this run directory and this database do not belong together",
                )
            self.done(exchange.id, checkpoint=False)
            replayed += 1
        if replayed:
            self.write(self.snapshot())
        return replayed

    def done(self, exchange: int, *, checkpoint: bool = True) -> None:
        """The learner has learnt from the committed exchange `exchange` (call it holding `lock`); every
        `every` inputs, a snapshot goes to the writer."""
        self.last, self.learnt = exchange, self.learnt + 1
        if checkpoint and self.learnt % self.every == 0:
            self._snapshots.put(self.snapshot())

    def snapshot(self) -> dict[str, Any]:
        """The checkpoint's payload as the learner is now: a copy (call it holding `lock`)."""
        config, learner = self.robot.config, self.robot.learner
        return {
            "experiment": config.as_dict(relative_to=self.run),
            "seed": 0,
            "episode": self.learnt,
            "learner_kind": learner.kind,
            "learner": learner.state_dict(),
            "executor_rng": copy.deepcopy(self.rng.bit_generator.state),
            "env": None,
            "last_exchange": self.last,
        }

    def write(self, payload: dict[str, Any]) -> Path:
        """The run directory (config, run info, learner) and a checkpoint as `payload` has them, after every
        snapshot taken before it (call it without holding `lock`)."""
        self.flush()
        with self._writing:
            return self._write(payload, whole=True)

    def flush(self) -> None:
        """Wait until the writer has written every snapshot given to it."""
        self._snapshots.join()

    def close(self) -> None:
        """Write what is queued and end the writer."""
        self.flush()
        self._snapshots.put(None)
        self._writer.join(timeout=60)

    def _write_in_turn(self) -> None:
        while True:
            payload = self._snapshots.get()
            try:
                if payload is None:
                    return
                with self._writing:
                    self._write(payload, whole=False)
            except Exception as error:  # a full disk: the next snapshot, or the stop's, tries again
                print(f"hmarl serve: {self.condition}'s checkpoint was not written ({error})", flush=True)
            finally:
                self._snapshots.task_done()

    def _write(self, payload: dict[str, Any], *, whole: bool) -> Path:
        """The checkpoint of `payload`, and with `whole` the run directory as it has it."""
        learner = self.robot.learner
        self.run.mkdir(parents=True, exist_ok=True)
        if whole:
            if self._shadow is None:
                self._shadow = load_run(self.source).learner
            self._shadow.load_state_dict(payload["learner"])
            learnt = {"from": str(self.source), "inputs": payload["episode"], "condition": self.condition}
            save_run(self.run, self.robot.config, self.robot.domain, 0, self._shadow, learnt)
        return checkpoints.write(self.run, payload, torch_format=learner.state_format == "torch", keep=2)
