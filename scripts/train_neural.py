"""Neural HSMQ-learning on the Quiz, the whole algorithm in one page, in the manner of CleanRL.

The hierarchy is walked by the library's rollout (`Executor.rollout`), and each primitive step is learnt from
as every library loop learns (`learn_from`: the step's SMDP transitions in order, then `end_step`); everything
else is here. Per subtask: a Q-network with a shared layer and two heads, Q(s, v, g) = Q_v(s, v) + Q_nv(s, g)
(the paper's two cooperating agents: one chooses what the robot says, the other how it moves), a replay buffer
of its SMDP transitions (TorchRL's, over tensordicts), a Polyak-averaged target network and Adam. Acting is
epsilon-greedy with the masked joint argmax over the allowed pairs; the update regresses Q(s, a) on

    y = R + gamma**tau * (1 - terminal) * max_{a' allowed in s'} Q_target(s', a')

Updates run on the library's clock: at the end of every `update_every`-th primitive step, each subtask makes
the updates it owes, one for every `update_every` transitions it stored from its `learning_starts`-th on. It
learns what `hmarl train configs/experiments/quiz_joint_neural.yaml` learns with the same seed (a test holds
the two together in float64: the same episodes, every weight to 1e-9), without the checkpoints, resume and K
seeds per process (`hmarl.learners.neural`). Copy it to try an idea.

    python scripts/train_neural.py --episodes 3000 --seed 1
    tensorboard --logdir runs
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")  # small networks: one thread is fastest
os.environ.setdefault("RL_LOGGING_LEVEL", "WARNING")

import numpy as np
import torch
from tensordict import TensorDict
from torch import nn
from torchrl.data import LazyTensorStorage, ReplayBuffer

from hmarl.domain.conditions import State
from hmarl.domain.spec import AllowedActions, Domain, JointAction, Subtask
from hmarl.envs.quiz import QuizEnv
from hmarl.executor import Executor
from hmarl.executor.contract import SubtaskTransition, UpdateStats, learn_from
from hmarl.files import write_atomic
from hmarl.learners.base import explore_draw, greedy_position
from hmarl.paths import QUIZ_DOMAIN, QUIZ_USERS
from hmarl.runs.monitor import Monitor
from hmarl.seeding import RunSeeds


@dataclass(frozen=True)
class Args:
    episodes: int = 3000
    """Episodes to train for."""
    seed: int = 0
    """The run's root seed: the user, the dialogues, exploration, the weights and replay draw from its
    streams."""
    gamma: float = 0.99
    """Discount (Figure 2's)."""
    epsilon: float = 0.01
    """Exploration rate (Figure 2's)."""
    hidden: int = 64
    """Width of the shared hidden layer."""
    lr: float = 1e-3
    """Adam's learning rate."""
    batch_size: int = 64
    """Transitions per update."""
    buffer_size: int = 50_000
    """Transitions a subtask's replay keeps."""
    learning_starts: int = 500
    """Transitions a subtask stores before its first update."""
    update_every: int = 4
    """Primitive steps between two rounds of updates, and transitions a subtask stores per update it owes."""
    target_rate: float = 0.01
    """The target network moves this fraction of the way to the network after every update."""
    grad_clip: float = 10.0
    """Largest gradient norm of an update."""
    dtype: str = "float32"
    """The networks' number type (float32 or float64)."""
    max_steps: int = 200
    """Cap on exchanges per dialogue."""
    log_every: int = 50
    """At most this many episodes per TensorBoard point."""
    out: str = "runs"
    """Where the run's directory goes."""


class FactoredQ(nn.Module):
    """Q(s, v, g) = Q_v(s, v) + Q_nv(s, g) over a one-hot code of the subtask's state; the two heads are the
    rows of one output layer, verbal first."""

    def __init__(
        self, inputs: int, verbal: int, nonverbal: int, args: Args, weights: torch.Generator
    ) -> None:
        super().__init__()
        dtype = getattr(torch, args.dtype)
        self.verbal = verbal
        self.body = nn.Linear(inputs, args.hidden, dtype=dtype)
        self.heads = nn.Linear(args.hidden, verbal + nonverbal, dtype=dtype)
        # nn.Linear's initialisation, U(+-1/sqrt(fan_in)), drawn from the run's `weights` stream in the
        # library's order and layout (the code's layer keeps a row per input), so that one seed gives the
        # library's weights.
        with torch.no_grad():
            for layer, drawn in ((self.body, (inputs, args.hidden)), (self.heads, None)):
                bound = 1 / math.sqrt(layer.in_features)
                weight = torch.empty(drawn or layer.weight.shape, dtype=dtype).uniform_(
                    -bound, bound, generator=weights
                )
                layer.weight.copy_(weight.T if drawn else weight)
                layer.bias.uniform_(-bound, bound, generator=weights)

    def forward(self, x_BI: torch.Tensor) -> torch.Tensor:
        heads_BO = self.heads(torch.relu(self.body(x_BI)))
        v = self.verbal
        q_BVG: torch.Tensor = heads_BO[:, :v, None] + heads_BO[:, None, v:]
        return q_BVG


class SubtaskLearner:
    """One subtask's network, target, optimiser and replay."""

    def __init__(self, domain: Domain, subtask: Subtask, args: Args, weights: torch.Generator, seed: int):
        self.sizes = [len(domain.variables[i].values) for i in subtask.variables]
        self.offsets = np.cumsum([0, *self.sizes[:-1]])
        self.dtype = getattr(torch, args.dtype)
        self.q = FactoredQ(sum(self.sizes), *subtask.joint_shape, args, weights)
        self.target = copy.deepcopy(self.q)
        self.optimizer = torch.optim.Adam(self.q.parameters(), lr=args.lr)
        self.replay = ReplayBuffer(storage=LazyTensorStorage(args.buffer_size), batch_size=args.batch_size)
        self.sampling = np.random.default_rng(seed)
        self.stored = 0
        self.updates = 0

    def encode(self, state: State) -> torch.Tensor:
        x_I = torch.zeros(sum(self.sizes), dtype=self.dtype)
        x_I[self.offsets + np.asarray(state)] = 1.0
        return x_I


class Learner:
    """Per-subtask factored Q-networks, trained from replay (see the module docstring)."""

    def __init__(self, domain: Domain, args: Args, seeds: RunSeeds) -> None:
        self.args = args
        weights = torch.Generator().manual_seed(seeds.integer("weights"))
        self.subtasks = [
            SubtaskLearner(domain, s, args, weights, seeds.integer("replay", s.index))
            for s in domain.subtasks
        ]
        self.steps = 0

    def act(
        self,
        subtask: Subtask,
        state: State,
        allowed: AllowedActions,
        rng: np.random.Generator,
        *,
        explore: bool,
    ) -> JointAction:
        pairs = allowed.pairs
        explored = explore_draw(len(pairs), rng, self.args.epsilon) if explore else None
        if explored is not None:
            return pairs[explored]
        mine = self.subtasks[subtask.index]
        with torch.no_grad():
            q_VG = mine.q(mine.encode(state)[None])[0]
        q_A = q_VG.reshape(-1)[torch.from_numpy(allowed.flat.copy())]  # the allowed pairs' joint values
        return pairs[greedy_position(q_A.numpy(), rng)]  # the masked joint argmax

    def learn(self, subtask: Subtask, t: SubtaskTransition) -> None:
        mine, args = self.subtasks[subtask.index], self.args
        mine.replay.add(
            TensorDict(
                state=mine.encode(t.state),
                action=torch.tensor(t.action[0] * subtask.joint_shape[1] + t.action[1]),
                reward=torch.tensor(t.reward, dtype=mine.dtype),
                discount=torch.tensor(args.gamma**t.tau * (1.0 - t.terminal), dtype=mine.dtype),
                next_state=mine.encode(t.next_state),
                next_mask=torch.from_numpy(t.next_allowed.mask.reshape(-1).copy()),
            )
        )
        mine.stored += 1

    def end_step(self) -> Sequence[tuple[Subtask, UpdateStats]]:
        """The clock: after every `update_every`-th primitive step, each subtask makes the updates it owes."""
        args = self.args
        self.steps += 1
        if self.steps % args.update_every == 0:
            for mine in self.subtasks:
                starts, every = args.learning_starts, args.update_every
                owed = 0 if mine.stored < starts else mine.stored // every - (starts - 1) // every
                while mine.updates < owed:
                    self.update(mine)
        return ()  # nothing measured for the library's logs: this page logs rewards only

    def update(self, mine: SubtaskLearner) -> None:
        args = self.args
        drawn = mine.sampling.integers(min(mine.stored, args.buffer_size), size=args.batch_size)
        batch = mine.replay.storage[torch.from_numpy(drawn)]
        with torch.no_grad():
            next_q_BA = (
                mine.target(batch["next_state"]).flatten(1).masked_fill(~batch["next_mask"], -torch.inf)
            )
            best_B = next_q_BA.max(dim=1).values.nan_to_num(neginf=0.0)  # a termination has no allowed a'
            y_B = batch["reward"] + batch["discount"] * best_B
        q_B = mine.q(batch["state"]).flatten(1).gather(1, batch["action"][:, None])[:, 0]
        loss = 0.5 * ((q_B - y_B) ** 2).mean()
        mine.optimizer.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(mine.q.parameters(), args.grad_clip)
        mine.optimizer.step()
        mine.updates += 1
        with torch.no_grad():
            torch._foreach_lerp_(list(mine.target.parameters()), list(mine.q.parameters()), args.target_rate)


def main(args: Args) -> Learner:
    run = Path(args.out) / f"quiz__neural__{args.seed}__{int(time.time())}"
    writer = Monitor(run, log_every=args.log_every, episodes=args.episodes)
    writer.text("config", "|setting|value|\n|-|-|\n" + "\n".join(f"|{k}|{v}|" for k, v in vars(args).items()))

    seeds = RunSeeds(args.seed)  # one root seed, spawned into named streams (hmarl.seeding)
    env = QuizEnv(domain=QUIZ_DOMAIN, sim=QUIZ_USERS, user_seed=seeds.sequence("user"))
    learner = Learner(env.domain, args, seeds)
    executor = Executor(env, learner, gamma=args.gamma, max_steps=args.max_steps)
    rng = seeds.generator("exploration")

    started, rewards = time.perf_counter(), []
    for episode in range(args.episodes):
        rollout = executor.rollout(rng, seed=seeds.integer("dialogues") if episode == 0 else None)
        for step in rollout:
            learn_from(learner, step.transitions)  # the SMDP transitions this step completed, then end_step
        rewards.append(rollout.stats.reward)
        writer.episode(episode + 1, rollout.stats, args.epsilon)
        if (episode + 1) % 500 == 0:
            print(f"episode {episode + 1}: mean reward of the last 500 {np.mean(rewards[-500:]):.2f}")

    writer.close()
    weights = {
        s.name: mine.q.state_dict() for s, mine in zip(env.domain.subtasks, learner.subtasks, strict=True)
    }
    write_atomic(run / "weights.pt", lambda stream: torch.save(weights, stream))
    print(f"{args.episodes} episodes in {time.perf_counter() - started:.1f} s; run in {run}")
    return learner


def parse() -> Args:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    for field in dataclasses.fields(Args):
        parser.add_argument(
            f"--{field.name.replace('_', '-')}", type=type(field.default), default=field.default
        )
    return Args(**vars(parser.parse_args()))


if __name__ == "__main__":
    main(parse())
