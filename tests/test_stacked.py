"""The batched update of K seeds' networks (`hmarl.learners.stacked`) against exact references: per seed it is
torch's own Adam and gradient clipping on that seed's network; a seed that is not due keeps every number; a
seed's update is the same in a stack of three as in a stack of one; a group of learners is each learner alone.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from hmarl.envs.quiz import QuizEnv
from hmarl.executor import Executor
from hmarl.learners import NeuralConfig, NeuralLearner, group_learners
from hmarl.learners.loss import SMDPQLoss
from hmarl.learners.networks import NetworkShape, SubtaskQNetwork
from hmarl.learners.replay import Pending
from hmarl.learners.stacked import SubtaskStack, updates_owed
from tests.test_neural import same_state

SHAPE = NetworkShape(
    sizes=(3, 4, 2),
    hidden=(5,),
    verbal=3,
    nonverbal=2,
    head="factored",
    rank=1,
    bias=True,
    dtype=torch.float64,
)
ROUNDS = 5
CONFIG = NeuralConfig(dtype="float64", batch_size=8, buffer_size=50, grad_clip=0.5, target="soft", lr=0.05)


def networks(count: int, first_seed: int = 0) -> list[SubtaskQNetwork]:
    made = []
    for seed in range(first_seed, first_seed + count):
        network = SubtaskQNetwork(SHAPE)
        network.initialise(torch.Generator().manual_seed(seed))
        made.append(network)
    return made


def filled(stack: SubtaskStack, labels: list[int] | None = None, rows: int = 30) -> None:
    """Random transitions into every seed's replay, each seed's drawn from its label (default: its number)."""
    replay = stack.replay
    for seed, label in enumerate(labels or range(stack.seeds)):
        draw = np.random.default_rng(7 + label)
        for _ in range(rows):
            mask = np.zeros(SHAPE.verbal * SHAPE.nonverbal, dtype=bool)
            mask[draw.choice(mask.size, size=3, replace=False)] = True
            number = replay._intern(mask)
            observation = tuple(int(draw.integers(n)) for n in SHAPE.sizes)
            following = tuple(int(draw.integers(n)) for n in SHAPE.sizes)
            terminal = bool(draw.random() < 0.2)
            action, reward, tau = int(draw.integers(6)), float(draw.normal()), int(draw.integers(1, 4))
            replay.pending[seed].append(
                Pending(observation, action, reward, tau, following, number, terminal)
            )


def test_each_seed_steps_as_torch_adam_with_clipping_on_its_own_network() -> None:
    own = networks(3)
    references = copy.deepcopy(own)
    targets = [copy.deepcopy(n).requires_grad_(False) for n in own]
    reference_targets = copy.deepcopy(targets)
    stack = SubtaskStack(own, targets, CONFIG, seeds=[1, 2, 3])
    filled(stack)
    optimisers = [torch.optim.Adam(n.parameters(), lr=CONFIG.lr) for n in references]
    for _ in range(ROUNDS):
        stack.update([True, True, True], [CONFIG.lr] * 3)
        batch = stack.replay.batch  # the batch that update drew
        assert batch is not None
        for seed, (network, target, optimiser) in enumerate(
            zip(references, reference_targets, optimisers, strict=True)
        ):
            loss = SMDPQLoss(network, target, gamma=CONFIG.gamma)(batch[seed])
            optimiser.zero_grad()
            loss["loss"].backward()
            torch.nn.utils.clip_grad_norm_(network.parameters(), CONFIG.grad_clip)  # type: ignore[arg-type]
            optimiser.step()
            with torch.no_grad():
                for t, p in zip(target.parameters(), network.parameters(), strict=True):
                    t.lerp_(p, CONFIG.target_rate)
        del batch
    for mine, theirs in zip(own, references, strict=True):
        for a, b in zip(mine.parameters(), theirs.parameters(), strict=True):
            torch.testing.assert_close(a, b, rtol=1e-10, atol=1e-12)
    for mine, theirs in zip(targets, reference_targets, strict=True):
        for a, b in zip(mine.parameters(), theirs.parameters(), strict=True):
            torch.testing.assert_close(a, b, rtol=1e-10, atol=1e-12)


def test_a_seed_not_due_keeps_every_number_and_draws_nothing() -> None:
    own = networks(3)
    stack = SubtaskStack(own, [copy.deepcopy(n) for n in own], CONFIG, seeds=[1, 2, 3])
    filled(stack)
    stack.update([True, True, True], [CONFIG.lr] * 3)
    before = (
        stack.flat.detach()[1].clone(),
        stack.target[1].clone(),  # type: ignore[index]
        stack.exp_avg[1].clone(),
        stack.exp_avg_sq[1].clone(),
        float(stack.steps[1]),
        stack.replay.generators[1].bit_generator.state,
    )
    moved = stack.flat.detach()[0].clone()
    stats = stack.update([True, False, True], [CONFIG.lr] * 3)
    after = (
        stack.flat.detach()[1],
        stack.target[1],  # type: ignore[index]
        stack.exp_avg[1],
        stack.exp_avg_sq[1],
        float(stack.steps[1]),
        stack.replay.generators[1].bit_generator.state,
    )
    assert stats[1] is None and stats[0] is not None and stats[2] is not None
    for a, b in zip(before[:4], after[:4], strict=True):
        assert torch.equal(a, b)
    assert before[4:] == after[4:]
    assert not torch.equal(moved, stack.flat.detach()[0]), "a due seed moved"


@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_a_seeds_update_is_the_same_in_a_stack_of_three_as_alone(dtype: str) -> None:
    config = NeuralConfig(dtype=dtype, batch_size=8, buffer_size=50)  # type: ignore[arg-type]
    shape = dict(SHAPE.__dict__, dtype=getattr(torch, dtype))
    made = []
    for seed in range(3):
        network = SubtaskQNetwork(NetworkShape(**shape))
        network.initialise(torch.Generator().manual_seed(seed))
        made.append(network)
    together = SubtaskStack(made, [copy.deepcopy(n) for n in made], config, seeds=[4, 5, 6])
    alone_network = copy.deepcopy(made[1])
    alone = SubtaskStack([alone_network], [copy.deepcopy(alone_network)], config, seeds=[5])
    filled(together)
    filled(alone, labels=[1])
    for _ in range(6):
        mine = together.update([True, True, True], [config.lr] * 3)[1]
        theirs = alone.update([True], [config.lr])[0]
        assert mine == theirs
    assert torch.equal(together.flat.detach()[1], alone.flat.detach()[0])
    for mine_parameter, theirs_parameter in zip(
        made[1].parameters(), alone_network.parameters(), strict=True
    ):
        assert torch.equal(mine_parameter, theirs_parameter)


def test_updates_owed_follow_every_update_every_th_transition_from_learning_starts() -> None:
    config = NeuralConfig(learning_starts=10, update_every=4)
    # Updates at the 12th, 16th, 20th transition (the old rule: stored >= 10 and stored % 4 == 0).
    expected = [sum(1 for n in range(1, stored + 1) if n >= 10 and n % 4 == 0) for stored in range(30)]
    assert [updates_owed(config, stored) for stored in range(30)] == expected


@pytest.mark.parametrize("clock", ["transitions", "steps"])
def test_a_group_of_learners_learns_as_each_alone(clock: str) -> None:
    config = NeuralConfig(
        hidden=(8,),
        learning_starts=40,
        batch_size=16,
        buffer_size=500,
        update_every=3,
        update_clock=clock,  # type: ignore[arg-type]
    )
    alone: list[tuple[NeuralLearner, QuizEnv]] = []
    grouped: list[tuple[NeuralLearner, QuizEnv]] = []
    for seed in (0, 1):
        for made in (alone, grouped):
            env = QuizEnv(user_seed=seed)
            made.append((NeuralLearner(env.domain, config, seed=seed), env))
    group = group_learners([learner for learner, _ in grouped])
    assert group is not None
    for learner, env in alone:
        executor = Executor(env, learner, max_steps=60)
        for episode in range(12):
            executor.run_episode(np.random.default_rng(episode), seed=7 if episode == 0 else None)
    # Lock-step: each grouped learner takes a step, then the group updates.
    executors = [Executor(env, learner, max_steps=60) for learner, env in grouped]
    for episode in range(12):
        first = 7 if episode == 0 else None
        rollouts = [iter(e.rollout(np.random.default_rng(episode), seed=first)) for e in executors]
        live = [True, True]
        while any(live):
            for number, steps in enumerate(rollouts):
                if not live[number]:
                    continue
                step = next(steps, None)
                if step is None:
                    live[number] = False
                    continue
                learner = grouped[number][0]
                for subtask, transition in step.transitions:
                    learner.learn(subtask, transition)
                learner.end_step()
            group.update()
    for (mine, _), (theirs, _) in zip(alone, grouped, strict=True):
        state = theirs.state_dict()
        assert sum(s["updates"] for s in state["subtasks"].values()) > 20
        assert same_state(mine.state_dict(), state)
        if clock == "steps":  # one update per round of 3 steps from the round a subtask held 40 transitions
            for part in state["subtasks"].values():
                assert part["updates"] <= state["steps"] // 3
            assert max(part["updates"] for part in state["subtasks"].values()) > state["steps"] // 3 - 40


def test_a_torch_adam_state_of_an_earlier_checkpoint_loads_and_steps_on_as_torch_adam() -> None:
    """Learners without replay saved torch.optim.Adam's own state; a row of a stack goes on from it
    exactly."""
    config = NeuralConfig(
        dtype="float64", batch_size=8, buffer_size=50, grad_clip=None, target="none", lr=0.05
    )
    (reference,) = networks(1)
    optimiser = torch.optim.Adam(reference.parameters(), lr=config.lr)
    loss = SMDPQLoss(reference, None, gamma=config.gamma)
    source = SubtaskStack(networks(1), None, config, seeds=[3])
    filled(source)

    def torch_step(batch: object) -> None:
        optimiser.zero_grad()
        loss(batch)["loss"].backward()
        optimiser.step()

    for _ in range(3):
        torch_step(source.replay.sample([True])[0])
    mine = SubtaskStack([copy.deepcopy(reference)], None, config, seeds=[1])
    mine.optimizer_load(0, optimiser.state_dict())
    assert mine.steps == [3]
    filled(mine)
    for _ in range(2):
        mine.update([True], [config.lr])
        torch_step(mine.replay.batch[0])  # the batch that update drew
    for a, b in zip(mine.network.parameters(), reference.parameters(), strict=True):
        torch.testing.assert_close(a, b, rtol=1e-10, atol=1e-12)
