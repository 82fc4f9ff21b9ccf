"""A run's randomness: one root `SeedSequence` from the run's seed, spawned into named, independent streams.

    stream        what it draws                                                   used by
    user          the simulated user (its profile: preferences, ability, ...)     the dialogue environment
    dialogues     the first reset's seed; the environment's own generator after   the environment (simulator)
    exploration   epsilon-greedy draws and ties                                   the executor
    weights       a network's initial weights                                     the neural learner
    replay        replay sampling, one child per subtask                          the neural learner

Stream i is `SeedSequence(seed, spawn_key=(i,))`, what `SeedSequence(seed).spawn(5)[i]` gives, so no two streams
of a run, nor two runs' streams, start alike (a plain `default_rng(seed)` beside `reset(seed=seed)` is the same
PCG64 stream twice: the numbers that made the user would make its first dialogue). Evaluation, `hmarl simulate`
and `hmarl play` take their dialogues and choices from the streams of their own seed, and the user from the
run's. The streams' order is fixed: a new stream is appended, so that seeded results stay as they were.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

STREAMS = ("user", "dialogues", "exploration", "weights", "replay")


@dataclass(frozen=True)
class RunSeeds:
    """The named streams of one seed (see the module docstring)."""

    seed: int

    def __post_init__(self) -> None:
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer) or self.seed < 0:
            raise ValueError(f"a seed is a whole number of at least 0, got {self.seed!r}")

    def sequence(self, stream: str, *key: int) -> np.random.SeedSequence:
        """The stream's `SeedSequence`; `key` names a child of it (the replay of subtask k: `("replay", k)`)."""
        if stream not in STREAMS:
            raise KeyError(f"no seed stream {stream!r} (streams: {', '.join(STREAMS)})")
        return np.random.SeedSequence(int(self.seed), spawn_key=(STREAMS.index(stream), *key))

    def generator(self, stream: str, *key: int) -> np.random.Generator:
        """A numpy generator on the stream."""
        return np.random.default_rng(self.sequence(stream, *key))

    def integer(self, stream: str, *key: int) -> int:
        """A 63-bit whole number from the stream, for what takes an integer seed (gymnasium's `reset(seed=)`,
        `torch.Generator.manual_seed`)."""
        return int(self.sequence(stream, *key).generate_state(1, np.uint64)[0] >> np.uint64(1))
