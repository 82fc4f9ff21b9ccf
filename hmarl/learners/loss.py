"""HSMQ's update as a TorchRL loss: SMDP-discounted targets over masked joint actions, for one subtask.

For a batch of a subtask's SMDP transitions (s, a, R, tau, s', terminal, allowed mask of s'):

    y = R + gamma**tau * (1 - terminal) * max_{a' allowed in s'} Q_target(s', a')
    loss = mean over the batch of weight * l(y - Q(s, a)),   l(d) = d**2 / 2 (`l2`) or Huber (`smooth_l1`)

A batch may carry a leading seed dimension, [K, B], for the K networks of one subtask stacked side by side
(`hmarl.learners.stacked`): the loss is then the sum over seeds of each seed's mean over its batch, so that
each seed's gradient is its own, and the statistics are per seed.

TorchRL's `DQNLoss` computes the same target on a network that outputs the whole joint grid, but runs at a
fraction of a plain PyTorch loop's speed, and its multi-agent losses (VDN, QMIX) take the max per agent, which
ignores the joint mask and overestimates. This loss gathers Q(s, a) from the heads without building the grid,
and masks the target's grid with `where` over the stored boolean mask. With `l2` the gradient with respect to
Q(s, a) is exactly Q(s, a) - y, so plain SGD with learning rate alpha is the tabular update.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule

from hmarl.learners.base import smdp_target
from hmarl.learners.keys import (
    ACTION,
    NEXT_MASK,
    NEXT_OBSERVATION,
    OBSERVATION,
    REWARD,
    STEPS,
    TERMINATED,
    WEIGHT,
)

LossFunction = Literal["l2", "smooth_l1"]


class QNetwork(Protocol):
    """What the loss reads of a network: one subtask's (`hmarl.learners.networks.SubtaskQNetwork`), or K of
    them stacked (`hmarl.learners.stacked.StackedQ`), whose tensors have a leading seed dimension."""

    def __call__(self, observation: torch.Tensor) -> torch.Tensor:
        """Q(s, a) of every joint action, [..., B, A]."""
        ...

    def head_values(self, observation: torch.Tensor) -> torch.Tensor: ...

    def pair_values(self, heads: torch.Tensor, action: torch.Tensor) -> torch.Tensor: ...


class SMDPQLoss(LossModule):  # type: ignore[misc]  # torchrl has no type hints
    """The loss of one subtask's Q-network on a batch of its SMDP transitions (see the module docstring).

    Args:
        network: the subtask's Q-network, trained.
        target: the network the bootstrap is evaluated with (a target network), or None for `network` itself.
        gamma: the discount, raised per sample to the transition's duration tau.
        loss_function: `l2` (half the squared TD error) or `smooth_l1` (Huber, delta 1).
    """

    @dataclass
    class _AcceptedKeys:
        """The tensordict keys this loss reads; TorchRL's names (`steps_to_next_obs` is tau)."""

        observation: NestedKey = OBSERVATION
        action: NestedKey = ACTION
        steps: NestedKey = STEPS
        reward: NestedKey = REWARD
        next_observation: NestedKey = NEXT_OBSERVATION
        next_mask: NestedKey = NEXT_MASK
        terminated: NestedKey = TERMINATED
        weight: NestedKey = WEIGHT

    default_keys = _AcceptedKeys
    out_keys = ["loss", "seed_loss", "td_error", "q"]  # noqa: RUF012 - TorchRL's LossModule declares it so
    """The loss minimised, and (without gradient, per seed if the batch has a seed dimension) the mean loss
    over the batch, its mean absolute TD error and mean Q(s, a)."""

    def __init__(
        self,
        network: QNetwork,
        target: QNetwork | None,
        *,
        gamma: float,
        loss_function: LossFunction = "l2",
    ) -> None:
        super().__init__()
        self.network = network
        self.target_network = target
        self.gamma = gamma
        self.loss_function = loss_function

    def _forward_value_estimator_keys(self, **kwargs: object) -> None:
        """No value estimator: the SMDP target is computed here."""

    def targets(self, tensordict: TensorDictBase) -> torch.Tensor:
        """y per sample, without gradient."""
        keys = self.tensor_keys
        bootstrap = self.network if self.target_network is None else self.target_network
        with torch.no_grad():
            q_BA = bootstrap(tensordict.get(keys.next_observation))
            masked_BA = torch.where(tensordict.get(keys.next_mask), q_BA, -torch.inf)
            terminal_B = tensordict.get(keys.terminated)
            # A terminal row's mask may be empty (its max is -inf): give it 0, which (1 - terminal) cancels.
            next_max_B = torch.where(terminal_B, 0.0, masked_BA.amax(dim=-1))
            target_B: torch.Tensor = smdp_target(
                tensordict.get(keys.reward),
                tensordict.get(keys.steps).to(q_BA.dtype),
                terminal_B.to(q_BA.dtype),
                next_max_B,
                gamma=self.gamma,
            )
            return target_B

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        keys = self.tensor_keys
        target_B = self.targets(tensordict)
        heads_BO = self.network.head_values(tensordict.get(keys.observation))
        q_B = self.network.pair_values(heads_BO, tensordict.get(keys.action))
        error_B = q_B - target_B
        if self.loss_function == "l2":
            per_sample_B = 0.5 * error_B.square()
        else:
            per_sample_B = torch.nn.functional.smooth_l1_loss(q_B, target_B, reduction="none")
        weight_B = tensordict.get(keys.weight, None)
        if weight_B is not None:
            per_sample_B = per_sample_B * weight_B
        seed_loss = per_sample_B.mean(dim=-1)
        with torch.no_grad():
            td_error, q = error_B.abs().mean(dim=-1), q_B.mean(dim=-1)
        return TensorDict(
            loss=seed_loss.sum(), seed_loss=seed_loss.detach(), td_error=td_error, q=q, batch_size=[]
        )
