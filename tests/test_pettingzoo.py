"""The hierarchy as a PettingZoo AEC environment: `verbal` then `nonverbal` each exchange, one shared reward.

It passes PettingZoo's API test on the Quiz, on the gesture-aware Quiz and on Taxi; an exchange under it is
the TorchRL environment's step with the same joint action (the one walker); and TorchRL's PettingZoo wrapper
collects from it with a random masked policy.
"""

from __future__ import annotations

from typing import cast

import numpy as np
import pytest
import torch
from pettingzoo.test import api_test
from tensordict import TensorDictBase
from torchrl.collectors import Collector
from torchrl.envs.libs.pettingzoo import PettingZooWrapper

from hmarl.domain.loader import load_domain
from hmarl.envs.bound import BoundEnv
from hmarl.envs.pettingzoo import HierarchyAEC, make_pettingzoo_env
from hmarl.envs.quiz import QuizEnv
from hmarl.envs.torchrl import HierarchyEnv
from hmarl.paths import CONFIGS, QUIZ_GESTURE_AWARE
from hmarl.runs.config import load_experiment
from hmarl.runs.factory import make_env
from hmarl.runs.restrictions import make_restriction


@pytest.mark.parametrize("domain", ["quiz", "quiz_gesture_aware", "taxi"])
def test_the_api_test_passes(domain: str) -> None:
    if domain == "taxi":
        env = HierarchyAEC(BoundEnv(load_domain(CONFIGS / "domains" / "taxi.yaml")), max_steps=100)
    else:
        path = QUIZ_GESTURE_AWARE if domain == "quiz_gesture_aware" else CONFIGS / "domains" / "quiz.yaml"
        env = HierarchyAEC(QuizEnv(domain=path, user_seed=3), max_steps=100)
    api_test(env, num_cycles=1500)


def test_the_api_test_passes_on_the_wrapped_environment() -> None:
    api_test(make_pettingzoo_env(QuizEnv(user_seed=4), max_steps=100), num_cycles=1000)


def _random_exchanges(aec: HierarchyAEC, flat: HierarchyEnv, seed: int, exchanges: int) -> int:
    """Play `exchanges` random masked exchanges under `aec`, the same joint actions under `flat`: every mask,
    reward and end must agree. The number of episodes ended."""
    rng = np.random.default_rng(seed)
    aec.reset(seed=seed)
    flat.set_seed(seed)
    expected = flat.reset()
    ended = 0
    for _ in range(exchanges):
        joint = expected["action_mask"].numpy().reshape(aec.verbal_acts, aec.gestures)
        seen = aec.observe("verbal")
        assert np.array_equal(seen["action_mask"].astype(bool), joint.any(axis=1))
        verbal = int(rng.choice(np.flatnonzero(seen["action_mask"])))
        aec.step(verbal)
        seen = aec.observe("nonverbal")
        assert aec.agent_selection == "nonverbal" and seen["observation"][-1] == verbal
        assert np.array_equal(seen["action_mask"].astype(bool), joint[verbal])
        gesture = int(rng.choice(np.flatnonzero(seen["action_mask"])))
        aec.step(gesture)
        expected = flat.step(expected.set("action", torch.tensor(verbal * aec.gestures + gesture)))["next"]
        reward = float(expected["reward"])
        assert aec.rewards == {"verbal": reward, "nonverbal": reward}
        assert aec.terminations["verbal"] == bool(expected["terminated"])
        assert aec.truncations["nonverbal"] == bool(expected["truncated"])
        if bool(expected["done"]):
            ended += 1
            for agent in ("verbal", "nonverbal"):
                assert aec.agent_selection == agent
                aec.step(None)
            assert aec.agents == []
            aec.reset(seed=seed + ended)
            flat.set_seed(seed + ended)
            expected = flat.reset()
    return ended


@pytest.mark.parametrize("experiment", ["quiz_joint_tabular", "quiz_handcoded"])
def test_an_exchange_is_the_torchrl_environments_step(experiment: str) -> None:
    config = load_experiment(CONFIGS / "experiments" / f"{experiment}.yaml")
    envs = [make_env(config, seed=5) for _ in range(2)]
    restriction = make_restriction(config, envs[0].domain)
    aec = HierarchyAEC(envs[0], max_steps=60, restriction=restriction)
    flat = HierarchyEnv(envs[1], max_steps=60, restriction=restriction)
    assert _random_exchanges(aec, flat, seed=11, exchanges=400) >= 3


def test_an_action_not_allowed_is_refused_naming_the_agent() -> None:
    aec = HierarchyAEC(QuizEnv(user_seed=0))
    aec.reset(seed=0)
    forbidden = int(np.flatnonzero(aec.observe("verbal")["action_mask"] == 0)[0])
    with pytest.raises(ValueError, match="verbal action"):
        aec.step(forbidden)


def test_torchrls_pettingzoo_wrapper_collects_with_a_random_masked_policy() -> None:
    aec = make_pettingzoo_env(QuizEnv(user_seed=2), max_steps=50)
    groups = {"verbal": ["verbal"], "nonverbal": ["nonverbal"]}
    env = PettingZooWrapper(env=aec, use_mask=True, group_map=groups, categorical_actions=True, seed=0)
    generator = torch.Generator().manual_seed(0)

    def policy(td: TensorDictBase) -> TensorDictBase:
        for group in groups:
            mask = td[group, "action_mask"]
            weights = mask.float() + (~mask.any(-1, keepdim=True)).float()  # not its turn: any action
            td[group, "action"] = torch.multinomial(weights, 1, generator=generator).squeeze(-1)
        return td

    collector = Collector(env, policy, frames_per_batch=100, total_frames=400)
    batches = list(collector)
    collector.shutdown()
    data = cast(TensorDictBase, torch.cat(batches))
    assert data.batch_size[0] == 400
    acting = data["verbal", "mask"].squeeze(-1), data["nonverbal", "mask"].squeeze(-1)
    assert bool((acting[0] ^ acting[1]).all()), "exactly one agent acts in each step"
    for group, turn in zip(groups, acting, strict=True):  # the acting agent's action is one its mask allows
        chosen = data[group, "action"][turn]
        assert bool(data[group, "action_mask"][turn].gather(-1, chosen[:, None]).all())
    assert int(data["next", "done"].sum()) >= 2
    rewards = data["next", "verbal", "reward"], data["next", "nonverbal", "reward"]
    assert float(rewards[0].abs().sum()) > 0
