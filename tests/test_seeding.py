"""A run's seed spawned into named streams (`hmarl.seeding`): no two streams of a run, nor of two runs, start
alike, and each consumer draws from its own."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from gymnasium.utils.seeding import np_random

from hmarl.envs.dialogue import DialogueEnv
from hmarl.paths import CONFIGS
from hmarl.runs.config import load_experiment
from hmarl.runs.factory import make_env
from hmarl.seeding import STREAMS, RunSeeds

SEEDS = range(12)
SUBTASKS = range(6)


def first_draws(seeds: RunSeeds) -> dict[str, tuple[int, ...]]:
    """The first numbers each consumer of a run draws, as the library makes its generators."""
    draws: dict[str, tuple[int, ...]] = {}
    user = seeds.generator("user")
    draws["user"] = tuple(user.integers(2**63, size=4).tolist())
    dialogues, _ = np_random(seeds.integer("dialogues"))  # what reset(seed=...) makes of the integer
    draws["dialogues"] = tuple(dialogues.integers(2**63, size=4).tolist())
    draws["exploration"] = tuple(seeds.generator("exploration").integers(2**63, size=4).tolist())
    weights = torch.Generator().manual_seed(seeds.integer("weights"))
    draws["weights"] = tuple(torch.randint(2**62, (4,), generator=weights).tolist())
    for subtask in SUBTASKS:
        replay = torch.Generator().manual_seed(seeds.integer("replay", subtask))
        draws[f"replay/{subtask}"] = tuple(torch.randint(2**62, (4,), generator=replay).tolist())
    return draws


def test_no_two_streams_start_alike() -> None:
    seen: dict[int, tuple[int, str]] = {}
    for seed in SEEDS:
        for stream, numbers in first_draws(RunSeeds(seed)).items():
            for number in numbers:
                assert number not in seen, ((seed, stream), seen[number])
                seen[number] = (seed, stream)
    assert len(seen) == len(SEEDS) * (len(STREAMS) - 1 + len(SUBTASKS)) * 4


def test_the_streams_are_apart_from_a_plain_generator_of_the_seed() -> None:
    """The coincidence that was: default_rng(seed) for the user and reset(seed=seed) for the dialogue."""
    for seed in SEEDS:
        plain = tuple(np.random.default_rng(seed).integers(2**63, size=4).tolist())
        assert plain not in first_draws(RunSeeds(seed)).values()


def test_a_runs_user_comes_from_its_user_stream_and_its_dialogues_from_theirs() -> None:
    config = load_experiment(CONFIGS / "experiments" / "quiz_joint_tabular.yaml")
    env = make_env(config, seed=5)
    assert isinstance(env, DialogueEnv)
    seeds = RunSeeds(5)
    env.reset(seed=seeds.integer("dialogues"))
    assert env.user == env.simulator.new_user(seeds.generator("user"))
    assert env.user != env.simulator.new_user(np.random.default_rng(5))
    other = make_env(config, seed=6)
    assert isinstance(other, DialogueEnv)
    other.reset(seed=seeds.integer("dialogues"))
    assert other.user != env.user, "another run's user, with the same dialogues"


def test_a_stream_is_named_and_a_seed_whole() -> None:
    with pytest.raises(KeyError, match="no seed stream 'users'"):
        RunSeeds(0).sequence("users")
    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match="a seed is a whole number"):
            RunSeeds(bad)  # type: ignore[arg-type]
