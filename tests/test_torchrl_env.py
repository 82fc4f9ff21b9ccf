"""The hierarchy as a flat TorchRL environment: specs, the joint mask, seeded rollouts."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from hmarl.domain.loader import load_domain
from hmarl.envs.bound import BoundEnv
from hmarl.envs.quiz import QuizEnv
from hmarl.envs.torchrl import HierarchyEnv, make_torchrl_env
from hmarl.paths import CONFIGS


def test_check_env_specs_passes_on_the_quiz_and_on_taxi() -> None:
    check_env_specs(make_torchrl_env(QuizEnv(), max_steps=60), seed=0)
    check_env_specs(make_torchrl_env(BoundEnv(load_domain(CONFIGS / "domains" / "taxi.yaml"))), seed=0)


def test_the_first_mask_is_what_the_root_allows() -> None:
    quiz = QuizEnv()
    env = HierarchyEnv(quiz)
    first = env.reset()
    domain = quiz.domain
    root = domain.subtasks[domain.root]
    expected = torch.zeros(env.actions, dtype=torch.bool)
    for verbal_slot, nonverbal_slot in root.allowed(quiz.state):
        if root.slot_child(verbal_slot) is None:
            expected[root.verbal[verbal_slot] * env.gestures + root.nonverbal[nonverbal_slot]] = True
    assert torch.equal(first["action_mask"], expected)
    assert int(first["subtask"]) == domain.root


def rollout(seed: int) -> TensorDict:
    env = make_torchrl_env(QuizEnv(), max_steps=80)
    env.set_seed(seed)
    torch.manual_seed(seed)  # TorchRL's random actions draw from torch's global generator
    return env.rollout(80, break_when_any_done=True)


def test_random_rollouts_take_only_allowed_joint_actions_and_are_seeded() -> None:
    first, again, other = rollout(1), rollout(1), rollout(2)
    assert first.batch_size[0] > 5
    chosen = first["action"]
    assert bool(first["action_mask"].gather(1, chosen[:, None]).all())
    assert torch.equal(first["action"], again["action"]) and torch.equal(
        first["next", "reward"], again["next", "reward"]
    )
    assert first.batch_size != other.batch_size or not torch.equal(first["action"], other["action"])
    assert bool(first["next", "done"][-1])


def test_a_joint_action_the_hierarchy_does_not_allow_is_refused() -> None:
    env = HierarchyEnv(QuizEnv())
    state = env.reset()
    forbidden = int(torch.nonzero(~state["action_mask"])[0])
    with pytest.raises(ValueError, match="not allowed"):
        env.step(state.set("action", torch.tensor(forbidden)))


@pytest.mark.parametrize("baseline", ["handcoded", "verbal_only"])
def test_under_a_baseline_only_its_gestures_are_offered(baseline: str) -> None:
    """The executor's semantics: a hand-coded baseline's robot makes each verbal action's own gesture (or none
    where the constraints forbid it), a verbal-only one never gestures."""
    from hmarl.domain.baselines import handcoded, verbal_only

    quiz = QuizEnv(user_seed=4)
    restriction = (
        handcoded(quiz.domain, CONFIGS / "baselines" / "quiz_handcoded_gestures.yaml")
        if baseline == "handcoded"
        else verbal_only(quiz.domain)
    )
    env = make_torchrl_env(quiz, max_steps=60, restriction=restriction)
    base = env.base_env
    offered = 0
    for seed in range(3):
        env.set_seed(seed)
        rollout = env.rollout(60, break_when_any_done=True)
        for mask in rollout["action_mask"]:
            for action in torch.nonzero(mask).flatten().tolist():
                verbal, gesture = divmod(action, base.gestures)
                assert gesture in (restriction.gestures[verbal], quiz.domain.none_gesture), (verbal, gesture)
                offered += 1
    assert offered > 100
    free = HierarchyEnv(QuizEnv(user_seed=4))
    free.reset()
    assert len(free.executable((quiz.domain.root,), free.env.state)) > len(
        base.executable((quiz.domain.root,), quiz.domain.initial_state())
    ), "without the restriction, more gestures"
