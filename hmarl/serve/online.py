"""An online condition's learner: one learner for every participant of the condition, learning from each of
their inputs in the order they are committed.

Its updates are serialised (`lock`: a request of the condition rebuilds its game, learns, decides and commits
while holding it), so the order of commits is the order of learning. It is kept as a run directory,
`DIR/config.yaml`, `run.json` and the learner's file, so that `hmarl evaluate DIR` and `hmarl play DIR` work
on it, with a checkpoint (`DIR/checkpoints/`, the format of a training run's) every `every` inputs and when
the server stops; the checkpoint names the last exchange it holds. After a restart the learner loads that
checkpoint and replays, in the order committed, every exchange of the condition since: each game is rebuilt up
to that input, the learner learns from the step it completed and decides again, and its decisions must be the
ones stored (else the store and the checkpoint do not belong together, and it says so). The learner comes out
bit for bit as one never stopped, the tabular and the neural one (tested, tensor for tensor, replay buffers,
optimisers and their generators included); for the neural one this holds on one machine and torch build, whose
CPU kernels are deterministic, not across builds.
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

from hmarl.errors import ConfigError
from hmarl.play.session import save_run
from hmarl.runs import checkpoints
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
            self.checkpoint()
        return replayed

    def done(self, exchange: int, *, checkpoint: bool = True) -> None:
        """The learner has learnt from the committed exchange `exchange` (call it holding `lock`)."""
        self.last, self.learnt = exchange, self.learnt + 1
        if checkpoint and self.learnt % self.every == 0:
            self.checkpoint()

    def checkpoint(self) -> Path:
        """The run directory as it is now (config, run info, learner) and a checkpoint of every state."""
        config, learner = self.robot.config, self.robot.learner
        self.run.mkdir(parents=True, exist_ok=True)
        learnt = {"from": str(self.source), "inputs": self.learnt, "condition": self.condition}
        save_run(self.run, config, self.robot.domain, 0, learner, learnt)
        payload = {
            "experiment": config.as_dict(relative_to=self.run),
            "seed": 0,
            "episode": self.learnt,
            "learner_kind": learner.kind,
            "learner": learner.state_dict(),
            "executor_rng": self.rng.bit_generator.state,
            "env": None,
            "last_exchange": self.last,
        }
        return checkpoints.write(self.run, payload, torch_format=learner.state_format == "torch", keep=2)
