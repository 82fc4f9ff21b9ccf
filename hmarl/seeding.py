"""Every random generator of hmarl, from a named stream: a run's streams, and the streams that are the same in
every run.

A run's randomness is one root `SeedSequence` from the run's seed, spawned into named, independent streams:

    stream        what it draws                                                   used by
    user          the simulated user (its profile: preferences, ability, ...)     the dialogue environment
    dialogues     the first reset's seed; the environment's own generator after   the environment (simulator)
    exploration   epsilon-greedy draws and ties                                   the executor
    weights       a network's initial weights                                     the neural learner
    replay        replay sampling, one child per subtask                          the neural learner

Stream i is `SeedSequence(seed, spawn_key=(i,))`, what `SeedSequence(seed).spawn(5)[i]` gives, so no two
streams of a run, nor two runs' streams, start alike (a plain `default_rng(seed)` beside `reset(seed=seed)` is
the same PCG64 stream twice: the numbers that made the user would make its first dialogue). Evaluation, `hmarl
simulate` and `hmarl play` take their dialogues and choices from the streams of their own seed, and the user
from the run's. The streams' order is fixed: a new stream is appended, so that seeded results stay as they
were.

The fixed streams (`fixed`) draw what must not depend on any run's seed:

    stream        what it draws                                                   used by
    bootstrap     the resamples of every paired bootstrap                         `hmarl.stats`
    population    the users that estimate the population-fixed gestures           `hmarl.runs.restrictions`
    ties          the choice among equal values where no run's stream is given    the API, a served game
    order         a user study's orders of conditions (keys: its seed, and a      `hmarl.serve.order`
                  participant's number)
    games         a user study's games' seeds (keys: its seed, a participant's     `hmarl.serve.order`
                  number and the game's)
    copy_search   the users, dialogues and choices that search the population-     `hmarl.runs.restrictions`
                  fixed gestures for a copy
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

STREAMS = ("user", "dialogues", "exploration", "weights", "replay")
FIXED: dict[str, Callable[..., np.random.SeedSequence]] = {
    "bootstrap": lambda: np.random.SeedSequence(0),
    "population": lambda: np.random.SeedSequence(0, spawn_key=(1000,)),
    "ties": lambda: np.random.SeedSequence(0),
    "order": lambda *key: np.random.SeedSequence([*key, 0x0ADE]),
    "games": lambda *key: np.random.SeedSequence(list(key)),
    "copy_search": lambda: np.random.SeedSequence(0, spawn_key=(1001,)),
}
"""How each fixed stream's `SeedSequence` is made from its keys. The bootstrap's is `SeedSequence(0)`, what
`default_rng(0)` draws from; the population's a child of it that no run's stream is."""


@dataclass(frozen=True)
class RunSeeds:
    """The named streams of one seed (see the module docstring)."""

    seed: int

    def __post_init__(self) -> None:
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer) or self.seed < 0:
            raise ValueError(f"a seed is a whole number of at least 0, got {self.seed!r}")

    def sequence(self, stream: str, *key: int) -> np.random.SeedSequence:
        """The stream's `SeedSequence`; `key` names a child of it (the replay of subtask k: `("replay",
        k)`)."""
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


def fixed_sequence(stream: str, *key: int) -> np.random.SeedSequence:
    """A fixed stream's `SeedSequence` (see the module docstring); `key` what it is drawn for (the study's
    seed, a participant's number), where the stream takes keys."""
    if stream not in FIXED:
        raise KeyError(f"no fixed stream {stream!r} (streams: {', '.join(FIXED)})")
    return FIXED[stream](*key)


def fixed(stream: str, *key: int) -> np.random.Generator:
    """A new generator on a fixed stream, at its start."""
    return np.random.default_rng(fixed_sequence(stream, *key))


def parse_seeds(spec: str) -> list[int]:
    """Seeds as a person writes them: `0-9` (a range, both ends included), `0,3,7` (a list), or a mix, `0-4,9`
    (a ValueError says what is wrong)."""
    seeds: list[int] = []
    for part in spec.split(","):
        found = re.fullmatch(r"\s*(\d+)\s*(?:-\s*(\d+)\s*)?", part)
        if found is None or (found[2] is not None and int(found[2]) < int(found[1])):
            raise ValueError(f"expected seeds such as 0-9 or 0,3,7, got {spec!r}")
        low = int(found[1])
        seeds.extend(range(low, int(found[2] or low) + 1))
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"a seed given twice in {spec!r}")
    return seeds
