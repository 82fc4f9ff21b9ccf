"""K seeds' networks of one subtask as one stacked tensor, updated in one batched call (issue 14).

A researcher runs many seeds of one configuration; a small network's update costs as much for its number of
torch operations (~10 us each on a laptop CPU) as for its arithmetic. So the K networks of a subtask, one per
seed, live side by side: all parameters of a seed's network are one row of `flat` [K, P] (its target network
one row of `target` [K, P], Adam's moments rows of `exp_avg`/`exp_avg_sq`), and one update of all K is a
handful of batched operations: `bmm` over the seed dimension, one gradient-norm per row, one Adam step over
[K, P], one Polyak average. Each seed's `SubtaskQNetwork` (what acting, `values`, TorchRL's modules and
checkpoints see) holds views of its row, so every update shows there at once.

Each seed keeps its own everything: weights, target, optimiser moments and step count, replay buffer and
sampling generator, counters. An update is made for the seeds that are due (`due`): when only some are, their
rows are gathered, updated as a stack of their own and written back, so that the others keep every number and
draw nothing, and a call costs what its due rows cost. Every due row goes through the same operations as in a
stack of one, and a seed alone is a stack of one: a seed learns the same way alone or in a batch. A learner without replay is a stack of one
too, whose storage holds the one transition it is learning from, a batch of one (`StackedReplay.latest`).

Plain SGD on a large one-hot code (`NetworkShape.sparse`: a `state_index` code over thousands of states, the
table-equivalent network) is sparse: the layer's hot rows are gathered as a tensor of their own, which the loss
differentiates, and the step adds their gradient back into those rows only, so an update costs what its batch
touches, not the thousands of rows of the code.

Replay: each seed's transitions of the subtask go to its rows of one stacked storage [K * size] (oldest
overwritten, as TorchRL's `LazyTensorStorage` with its round-robin writer); the rows that waited since the
last update of any seed are written in one indexed copy per key, and a batch of every seed is one indexed read
per key. TorchRL's `TensorDictReplayBuffer` writes one buffer per call (an `extend` costs ~300 us here, as much
for one row as for forty), so K buffers cannot be written or sampled in one call; the storage's layout and its
keys are TorchRL's (`hmarl.learners.keys`). Allowed-action masks of next states are stored as numbers into a
table of the distinct masks seen (a subtask sees a few hundred), not as one boolean grid per transition.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import torch
from torch import nn

from hmarl.domain.spec import AllowedActions
from hmarl.executor.contract import UpdateStats
from hmarl.learners.fused import ADAM_BETAS, ADAM_EPS, FusedUpdate
from hmarl.learners.keys import (
    ACTION,
    MASK_NUMBER,
    NEXT_MASK,
    NEXT_OBSERVATION,
    OBSERVATION,
    REWARD,
    STEPS,
    TERMINATED,
)
from hmarl.learners.networks import OneHotLinear, SubtaskQNetwork
from hmarl.learners.neural_config import NeuralConfig
from hmarl.random_state import generator_from, generator_state

if TYPE_CHECKING:
    from tensordict import TensorDict

    from hmarl.learners.loss import SMDPQLoss


class Pending(NamedTuple):
    """One SMDP transition of a seed's subtask, encoded, waiting to be written into the replay storage."""

    observation: tuple[int, ...]
    action: int
    reward: float
    tau: int
    next_observation: tuple[int, ...]
    mask: int
    """The next state's allowed mask, as its number in the stack's table of masks."""
    terminal: bool


@dataclass(frozen=True)
class _Layer:
    """Where one layer's weight and bias lie in a row of `flat`."""

    weight: slice
    weight_shape: tuple[int, ...]
    """One seed's weight: [inputs, outputs] on the one-hot code, nn.Linear's [outputs, inputs] after it."""
    bias: slice | None
    on_code: bool


class StackedQ(nn.Module):
    """K networks of one subtask evaluated side by side from rows of a stacked parameter tensor [K, P]: the
    `hmarl.learners.loss.QNetwork` that `SMDPQLoss` reads, on batches [K, B, ...]."""

    def __init__(self, stack: SubtaskStack, parameters: torch.Tensor) -> None:
        super().__init__()
        self.stack = stack
        self.use(parameters)

    def use(self, parameters: torch.Tensor) -> None:
        """Evaluate the networks of these rows [K', P] from now on."""
        seeds = parameters.shape[0]
        # Each layer's weight [K, ...] and bias [K, 1, O] as views of the rows, made once: a view costs an
        # operation per forward, and autograd can go back through the same view in every backward pass.
        self.layers = [
            (
                layer.on_code,
                parameters[:, layer.weight].view(seeds, *layer.weight_shape),
                None if layer.bias is None else parameters[:, layer.bias].unsqueeze(1),
            )
            for layer in self.stack.layers
        ]

    def head_values(self, observation_KBI: torch.Tensor) -> torch.Tensor:
        stack = self.stack
        x_KBF = observation_KBI
        for on_code, weight, bias_K1O in self.layers:
            if on_code:
                x_KBF = stack.on_code(x_KBF, weight, bias_K1O)
                continue
            x_KBF = torch.relu(x_KBF)
            weight_KFO = weight.transpose(1, 2)
            x_KBF = (
                torch.bmm(x_KBF, weight_KFO)
                if bias_K1O is None
                else torch.baddbmm(bias_K1O, x_KBF, weight_KFO)
            )
        return x_KBF

    def pair_values(self, heads_KBO: torch.Tensor, action_KB: torch.Tensor) -> torch.Tensor:
        seeds, batch = action_KB.shape
        network = self.stack.network
        return network.pair_values(heads_KBO.reshape(seeds * batch, -1), action_KB.reshape(-1)).view(
            seeds, batch
        )

    def forward(self, observation_KBI: torch.Tensor) -> torch.Tensor:
        seeds, batch = observation_KBI.shape[:2]
        heads_KBO = self.head_values(observation_KBI)
        return self.stack.network.joint_values(heads_KBO.reshape(seeds * batch, -1)).view(seeds, batch, -1)


class SubtaskStack:
    """One subtask's K networks, targets, optimiser state and replay storage (see the module docstring).

    Args:
        networks: each seed's network; its parameters are copied into a row and become views of that row.
        targets: each seed's target network (treated alike), or None without target networks.
        config: the learners' settings (all K share them).
        seeds: per seed, the seed of its replay sampling generator.
    """

    def __init__(
        self,
        networks: Sequence[SubtaskQNetwork],
        targets: Sequence[SubtaskQNetwork] | None,
        config: NeuralConfig,
        seeds: Sequence[int],
    ) -> None:
        self.config = config
        self.network = networks[0]
        self.seeds = len(networks)
        self.layers = self._layout(self.network)
        shape = self.network.shape
        self.dtype = shape.dtype
        self.offsets = self.network.offsets
        rows = [torch.cat([p.detach().reshape(-1) for p in net.parameters()]) for net in networks]
        self.flat = torch.stack(rows).requires_grad_(True)
        self.target: torch.Tensor | None = None
        if targets is not None:
            self.target = torch.stack([torch.cat([p.reshape(-1) for p in t.parameters()]) for t in targets])
        for k, network in enumerate(networks):
            _bind(network, self.flat.detach()[k], self.layers)
        for k, target in enumerate(targets or ()):
            assert self.target is not None
            _bind(target, self.target[k], self.layers)
        # Adam's moments (plain SGD keeps none: a table-equivalent network's rows would be most of the memory).
        width = self.flat.shape[1] if config.optimizer == "adam" else 0
        self.exp_avg = torch.zeros(self.seeds, width, dtype=self.dtype)
        self.exp_avg_sq = torch.zeros(self.seeds, width, dtype=self.dtype)
        self.sparse = shape.sparse
        self._hot: tuple[torch.Tensor, torch.Tensor] | None = None
        """Sparse: the hot positions [K, B, I] and gathered rows [K, B, I, O] of the last differentiated pass."""
        self.steps = [0] * self.seeds
        """Adam's step count of each seed."""
        self.online = StackedQ(self, self.flat)
        self.fused = (
            FusedUpdate(config, self.network, self.layers)
            if config.backend == "fused" and not self.sparse
            else None
        )
        """The update written out (`hmarl.learners.fused`), or None for the autograd reference."""
        # The same loss on networks rebuilt from the due seeds' gathered rows, when only some are due.
        self._partial = (
            StackedQ(self, self.flat),
            StackedQ(self, self.flat if self.target is None else self.target),
        )
        self.loss: SMDPQLoss | None = None
        """The reference's TorchRL loss (None on the fused backend, which imports neither torchrl nor
        tensordict)."""
        self._partial_loss: SMDPQLoss | None = None
        if self.fused is None:
            from hmarl.learners.loss import SMDPQLoss

            bootstrap = None if self.target is None else StackedQ(self, self.target)
            self.loss = SMDPQLoss(self.online, bootstrap, gamma=config.gamma, loss_function=config.loss)
            self._partial_loss = SMDPQLoss(
                self._partial[0], None if self.target is None else self._partial[1], gamma=config.gamma,
                loss_function=config.loss,
            )  # fmt: skip
        self.replay = StackedReplay(
            self.seeds, size=config.buffer_size if config.replay else 1,
            batch_size=config.batch_size if config.replay else 1, seeds=seeds, dtype=self.dtype,
            inputs=len(shape.sizes), actions=shape.verbal * shape.nonverbal, latest=not config.replay,
        )  # fmt: skip
        self.inputs = self.network.inputs
        self._fused_batch: dict[str, np.ndarray] | None = None
        """The replay's drawn rows as the fused update reads them, [K, B] numpy views made once."""
        self._fused_arrays: list[np.ndarray | None] = []

    @staticmethod
    def _layout(network: SubtaskQNetwork) -> list[_Layer]:
        layers: list[_Layer] = []
        modules = [m for m in (*network.trunk, network.heads) if isinstance(m, nn.Linear | OneHotLinear)]
        start = 0
        for module in modules:
            weight: torch.Tensor = module.weight
            weight_slice = slice(start, start + weight.numel())
            start += weight.numel()
            bias_slice = None
            bias: torch.Tensor | None = module.bias
            if bias is not None:
                bias_slice = slice(start, start + bias.numel())
                start += bias.numel()
            layers.append(
                _Layer(weight_slice, tuple(weight.shape), bias_slice, isinstance(module, OneHotLinear))
            )
        return layers

    def on_code(
        self, observation_KBI: torch.Tensor, weight_KDO: torch.Tensor, bias_K1O: torch.Tensor | None
    ) -> torch.Tensor:
        """The first layer, on the one-hot code of each seed's encoded states: the code multiplied out for a
        small code, its hot rows gathered for a large one (as `OneHotLinear`); sparse and differentiated, the
        gathered rows are a tensor of their own (see the module docstring)."""
        seeds, batch, _ = observation_KBI.shape
        columns_KBI = observation_KBI + self.offsets
        if self.sparse or self.inputs > OneHotLinear.dense_limit:
            rows_K11 = torch.arange(seeds).view(seeds, 1, 1)
            if self.sparse and torch.is_grad_enabled():
                hot_KBIO = weight_KDO.detach()[rows_K11, columns_KBI].requires_grad_(True)
                self._hot = (columns_KBI, hot_KBIO)
                out_KBO = hot_KBIO.sum(dim=2)
            else:
                out_KBO = weight_KDO[rows_K11, columns_KBI].sum(dim=2)
            return out_KBO if bias_K1O is None else out_KBO + bias_K1O
        code_KBD = torch.zeros(seeds, batch, self.inputs, dtype=self.dtype)
        code_KBD.scatter_(2, columns_KBI, 1.0)
        return (
            torch.bmm(code_KBD, weight_KDO)
            if bias_K1O is None
            else torch.baddbmm(bias_K1O, code_KBD, weight_KDO)
        )

    def update(self, due: Sequence[bool], learning_rates: Sequence[float]) -> list[UpdateStats | None]:
        """One update of every due seed's network from a batch of its replay (the others keep everything and
        draw nothing): loss, gradient-norm clipping per seed, the optimiser's step, the target's. When only some
        seeds are due, their rows are gathered and updated alone, so that a call costs what its due seeds' rows
        do, and then written back. Per seed, what it measured."""
        rows = [seed for seed, wanted in enumerate(due) if wanted]
        batch = self._fused_draw(due) if self.fused is not None else self.replay.sample(due)
        if len(rows) == self.seeds:
            out = self._learn(
                self.flat, self.target, self.exp_avg, self.exp_avg_sq, rows, learning_rates, batch
            )
        else:
            index = torch.tensor(rows)
            with torch.no_grad():
                flat = self.flat.index_select(0, index).requires_grad_(True)
                target = None if self.target is None else self.target.index_select(0, index)
                exp_avg, exp_avg_sq = (
                    self.exp_avg.index_select(0, index),
                    self.exp_avg_sq.index_select(0, index),
                )
            self._partial[0].use(flat)
            if target is not None:
                self._partial[1].use(target)
            gathered = (
                {name: array[rows] for name, array in batch.items()}
                if isinstance(batch, dict)
                else batch[index]
            )
            out = self._learn(flat, target, exp_avg, exp_avg_sq, rows, learning_rates, gathered, partial=True)
            with torch.no_grad():
                self.flat.index_copy_(0, index, flat)
                self.exp_avg.index_copy_(0, index, exp_avg)
                self.exp_avg_sq.index_copy_(0, index, exp_avg_sq)
                if self.target is not None and target is not None:
                    self.target.index_copy_(0, index, target)
        measured = out
        samples = self.replay.batch_size
        stats: list[UpdateStats | None] = [None] * self.seeds
        for position, seed in enumerate(rows):
            stats[seed] = UpdateStats(
                td_error=measured[1][position],
                q=measured[2][position],
                loss=measured[0][position],
                samples=samples,
            )
        return stats

    def _learn(
        self,
        flat: torch.Tensor,
        target: torch.Tensor | None,
        exp_avg: torch.Tensor,
        exp_avg_sq: torch.Tensor,
        rows: Sequence[int],
        learning_rates: Sequence[float],
        batch: TensorDict | dict[str, np.ndarray],
        *,
        partial: bool = False,
    ) -> list[list[float]]:
        """The update of the networks in `flat` (the stack's rows `rows`, every one due), in place, from their
        batch (a tensordict; on the fused backend its numpy arrays); per row its mean loss, mean absolute TD
        error and mean Q(s, a)."""
        config = self.config
        if isinstance(batch, dict):
            return self._learn_fused(flat, target, exp_avg, exp_avg_sq, rows, learning_rates, batch)
        loss = self._partial_loss if partial else self.loss
        assert loss is not None  # the reference backend's
        out: TensorDict = loss(batch)
        flat.grad = None
        out["loss"].backward()
        gradient_KP = flat.grad
        with torch.no_grad():
            measured: list[list[float]] = torch.stack([out["seed_loss"], out["td_error"], out["q"]]).tolist()
            if self.sparse:  # plain SGD, no clipping (`NetworkShape.sparse`)
                self._sparse_step(flat, gradient_KP, [learning_rates[seed] for seed in rows])
                return measured
            assert gradient_KP is not None
            if config.grad_clip is not None:
                norm_K1 = torch.linalg.vector_norm(gradient_KP, dim=1, keepdim=True)
                gradient_KP.mul_(torch.clamp(config.grad_clip / (norm_K1 + 1e-6), max=1.0))
            rates = [learning_rates[seed] for seed in rows]
            if config.optimizer == "adam":
                self._adam(flat, gradient_KP, exp_avg, exp_avg_sq, rows, rates)
            else:
                flat.sub_(gradient_KP * torch.tensor(rates, dtype=self.dtype).unsqueeze(1))
            if target is not None and config.target == "soft":
                target.lerp_(flat, config.target_rate)
        return measured

    def _learn_fused(
        self,
        flat: torch.Tensor,
        target: torch.Tensor | None,
        exp_avg: torch.Tensor,
        exp_avg_sq: torch.Tensor,
        rows: Sequence[int],
        learning_rates: Sequence[float],
        arrays: dict[str, np.ndarray],
    ) -> list[list[float]]:
        """`_learn` on the fused backend: the same update on numpy views of the same tensors."""
        assert self.fused is not None
        rates = [learning_rates[seed] for seed in rows]
        step_sizes, corrections = (
            self._adam_numbers(rows, rates) if self.config.optimizer == "adam" else ((), ())
        )
        own = flat is self.flat
        if own and not self._fused_arrays:  # the stack's own tensors: their numpy views made once
            self._fused_arrays = [
                tensor.detach().numpy() if tensor is not None else None
                for tensor in (self.flat, self.target, self.exp_avg, self.exp_avg_sq)
            ]
        numpy_flat, numpy_target, numpy_avg, numpy_avg_sq = (
            self._fused_arrays
            if own
            else [t.detach().numpy() if t is not None else None for t in (flat, target, exp_avg, exp_avg_sq)]
        )
        assert numpy_flat is not None and numpy_avg is not None and numpy_avg_sq is not None
        measured = self.fused.learn(
            self.replay.masks,
            numpy_flat,
            numpy_target,
            numpy_avg,
            numpy_avg_sq,
            step_sizes,
            corrections,
            rates,
            arrays,
        )
        result: list[list[float]] = measured.tolist()
        return result

    def _fused_draw(self, due: Sequence[bool]) -> dict[str, np.ndarray]:
        """A draw of the replay (`StackedReplay.draw`) as the fused update reads it: its rows as [K, B] numpy
        views, made once (every draw overwrites the same rows), named as `FusedUpdate.learn` names them."""
        drawn = self.replay.draw(due)
        if self._fused_batch is None:
            seeds, batch = self.seeds, self.replay.batch_size
            self._fused_batch = {
                name: drawn[key].numpy().reshape(seeds, batch, *drawn[key].shape[1:])
                for name, key in _FUSED_KEYS
            }
        return self._fused_batch

    def _adam_numbers(self, rows: Sequence[int], rates: Sequence[float]) -> tuple[list[float], list[float]]:
        """Each row's Adam step size lr / (1 - beta1**t) and correction sqrt(1 - beta2**t), its step count t moved
        on by one (in double precision, as torch.optim.Adam)."""
        beta1, beta2 = ADAM_BETAS
        step_sizes, corrections = [], []
        for seed, rate in zip(rows, rates, strict=True):
            self.steps[seed] += 1
            step = self.steps[seed]
            step_sizes.append(rate / (1 - beta1**step))
            corrections.append(math.sqrt(1 - beta2**step))
        return step_sizes, corrections

    def _sparse_step(
        self, flat: torch.Tensor, gradient_KP: torch.Tensor | None, rates: Sequence[float]
    ) -> None:
        """Plain SGD when the layer on the code was differentiated through its gathered rows: their gradient goes
        back into those rows, and the rest of the parameters (biases, later layers, if any) step densely."""
        assert self._hot is not None
        columns_KBI, hot_KBIO = self._hot
        self._hot = None
        rates_K = torch.tensor(rates, dtype=self.dtype)
        if gradient_KP is not None:
            flat.sub_(gradient_KP * rates_K.unsqueeze(1))
        if hot_KBIO.grad is not None:
            layer = self.layers[0]
            seeds = flat.shape[0]
            weight_KDO = flat.detach()[:, layer.weight].view(seeds, *layer.weight_shape)
            rows_K11 = torch.arange(seeds).view(seeds, 1, 1)
            step_KBIO = hot_KBIO.grad * rates_K.view(seeds, 1, 1, 1).neg()
            weight_KDO.index_put_((rows_K11, columns_KBI), step_KBIO, accumulate=True)

    def _adam(
        self,
        flat: torch.Tensor,
        gradient_KP: torch.Tensor,
        exp_avg: torch.Tensor,
        exp_avg_sq: torch.Tensor,
        rows: Sequence[int],
        rates: Sequence[float],
    ) -> None:
        """torch.optim.Adam's step (its formulas, bias corrections in double precision) with a step count per
        seed."""
        beta1, beta2 = ADAM_BETAS
        step_sizes, corrections = self._adam_numbers(rows, rates)
        exp_avg.lerp_(gradient_KP, 1 - beta1)
        exp_avg_sq.mul_(beta2).add_(gradient_KP.square().mul_(1 - beta2))
        numbers = torch.tensor([step_sizes, corrections], dtype=self.dtype).unsqueeze(2)
        denominator_KP = (exp_avg_sq.sqrt() / numbers[1]).add_(ADAM_EPS)
        flat.sub_(exp_avg * numbers[0] / denominator_KP)

    def copy_target(self, seed: int) -> None:
        """A hard target update of one seed: its target row becomes its network's row."""
        if self.target is not None:
            with torch.no_grad():
                self.target[seed].copy_(self.flat[seed])

    def optimizer_state(self, seed: int) -> dict[str, Any]:
        """One seed's optimiser state: Adam's moments and step count (plain SGD has only the count)."""
        if self.config.optimizer != "adam":
            return {"step": self.steps[seed]}
        return {
            "exp_avg": self.exp_avg[seed].clone(),
            "exp_avg_sq": self.exp_avg_sq[seed].clone(),
            "step": self.steps[seed],
        }

    def optimizer_load(self, seed: int, state: dict[str, Any]) -> None:
        if "param_groups" in state:  # a torch.optim state, as learners without replay saved it before 2026-12
            state = _from_torch_optim(state, self.exp_avg.shape[1], self.dtype)
        if self.config.optimizer != "adam":
            self.steps[seed] = int(state["step"])
            return
        for name in ("exp_avg", "exp_avg_sq"):
            saved = state[name]
            mine: torch.Tensor = getattr(self, name)
            if not isinstance(saved, torch.Tensor) or saved.shape != mine[seed].shape:
                raise ValueError(f"the optimiser's {name} has another shape")
            mine[seed].copy_(saved)
        self.steps[seed] = int(state["step"])


def _from_torch_optim(state: dict[str, Any], width: int, dtype: torch.dtype) -> dict[str, Any]:
    """A torch.optim.Adam or SGD state of one network (a state per parameter, in the network's order, which is
    the row's) as a row's state."""
    parameters = [state["state"].get(number, {}) for number in state["param_groups"][0]["params"]]
    if not any(parameters):  # SGD, or Adam before its first step
        zeros = torch.zeros(width, dtype=dtype)
        return {"exp_avg": zeros, "exp_avg_sq": zeros.clone(), "step": 0}
    return {
        "exp_avg": torch.cat([p["exp_avg"].reshape(-1) for p in parameters]).to(dtype),
        "exp_avg_sq": torch.cat([p["exp_avg_sq"].reshape(-1) for p in parameters]).to(dtype),
        "step": int(parameters[0]["step"]),
    }


def _bind(network: SubtaskQNetwork, row: torch.Tensor, layers: Sequence[_Layer]) -> None:
    """Make the network's parameters views of one row of a stack (no gradient: the stack is what learns)."""
    modules = [m for m in (*network.trunk, network.heads) if isinstance(m, nn.Linear | OneHotLinear)]
    for module, layer in zip(modules, layers, strict=True):
        module.weight = nn.Parameter(row[layer.weight].view(layer.weight_shape), requires_grad=False)
        if layer.bias is not None:
            module.bias = nn.Parameter(row[layer.bias], requires_grad=False)


class StackedReplay:
    """The replay storage of one subtask's K seeds: seed k's transition number n is row k * size + n % size.

    Args:
        count: seeds.
        size: transitions kept per seed (its oldest are overwritten).
        batch_size: transitions per drawn batch.
        seeds: per seed, the seed of its own sampling generator (a numpy one: a draw costs ~2 us, a torch
            generator's ~10 us, and K of them are drawn per update).
        dtype: the rewards' number type.
        inputs: numbers per encoded state.
        actions: joint actions of the subtask (the width of a mask).
        latest: a batch is each seed's latest transition, drawn from nothing (a learner without replay).
    """

    def __init__(
        self,
        count: int,
        *,
        size: int,
        batch_size: int,
        seeds: Sequence[int],
        dtype: torch.dtype,
        inputs: int,
        actions: int,
        latest: bool = False,
    ) -> None:
        self.count, self.size, self.batch_size, self.dtype = count, size, batch_size, dtype
        self.latest = latest
        self.inputs, self.actions = inputs, actions
        self.generators = [np.random.default_rng(seed) for seed in seeds]
        self.written = [0] * count
        """Per seed, the transitions written so far (the next one goes to row written % size)."""
        self.pending: list[list[Pending]] = [[] for _ in range(count)]
        self._storage: dict[str, torch.Tensor] | None = None
        self._masks = torch.ones(1, actions, dtype=torch.bool)
        self._mask_array = self._masks.numpy()
        """The distinct masks seen, by number; number 0 (every action) is what a row never written holds."""
        self._numbers: dict[int, int] = {}
        self._by_bytes: dict[bytes, int] = {self._masks[0].numpy().tobytes(): 0}
        self._held: list[AllowedActions] = []
        self._batch: TensorDict | None = None
        self._rows: dict[str, torch.Tensor] = {}
        """The last draw's rows [K * B] of each storage tensor, overwritten by every draw."""
        self._index: np.ndarray = np.zeros(count * batch_size, dtype=np.int64)
        self._arrays: dict[str, np.ndarray] | None = None
        """The storage's tensors as numpy views."""
        self._views: list[tuple[np.ndarray, np.ndarray]] | None = None
        """Each storage tensor and the batch's rows drawn from it, as numpy views."""

    @property
    def masks(self) -> np.ndarray:
        """The table of distinct masks [M, A], by number."""
        return self._mask_array

    def mask_number(self, allowed: AllowedActions) -> int:
        """The number of the allowed set's mask in the table (added when first seen)."""
        number = self._numbers.get(id(allowed))
        if number is None:
            number = self._intern(allowed.mask.reshape(-1))
            self._numbers[id(allowed)] = number
            self._held.append(allowed)  # keeps the id from being reused
        return number

    def _intern(self, mask: np.ndarray) -> int:
        key = np.ascontiguousarray(mask, dtype=bool).tobytes()
        number = self._by_bytes.get(key)
        if number is None:
            number = self._by_bytes[key] = len(self._masks)
            self._masks = torch.cat([self._masks, torch.from_numpy(mask.astype(bool)).unsqueeze(0)])
            self._mask_array = self._masks.numpy()
        return number

    def _tensors(self) -> dict[str, torch.Tensor]:
        if self._storage is None:
            rows, inputs = self.count * self.size, self.inputs
            self._storage = {
                OBSERVATION: torch.zeros(rows, inputs, dtype=torch.long),
                ACTION: torch.zeros(rows, dtype=torch.long),
                STEPS: torch.ones(rows, dtype=torch.long),
                "reward": torch.zeros(rows, dtype=self.dtype),
                "next_observation": torch.zeros(rows, inputs, dtype=torch.long),
                "mask": torch.zeros(rows, dtype=torch.long),
                # A row never written is terminal: it bootstraps on nothing, whatever it holds.
                "terminated": torch.ones(rows, dtype=torch.bool),
            }
        return self._storage

    def flush(self) -> None:
        """Write every seed's waiting transitions into its rows, in order, in one indexed copy per key."""
        rows: list[Pending] = []
        positions: list[int] = []
        for seed, waiting in enumerate(self.pending):
            if waiting:
                base, written = seed * self.size, self.written[seed]
                positions += [base + (written + i) % self.size for i in range(len(waiting))]
                rows += waiting
                self.written[seed] = written + len(waiting)
                self.pending[seed] = []
        if not rows:
            return
        storage = self._tensors()
        if self._arrays is None:  # numpy views of the storage: an indexed write costs a few microseconds
            self._arrays = {key: tensor.numpy() for key, tensor in storage.items()}
        arrays = self._arrays
        columns = list(zip(*rows, strict=True))
        observation, action, reward, tau, next_observation, mask, terminal = columns
        for key, values in (
            (OBSERVATION, observation),
            (ACTION, action),
            (STEPS, tau),
            ("reward", reward),
            ("next_observation", next_observation),
            ("mask", mask),
            ("terminated", terminal),
        ):
            arrays[key][positions] = values

    def draw(self, due: Sequence[bool]) -> dict[str, torch.Tensor]:
        """Rows [K * B] of each storage tensor, a batch drawn uniformly with replacement from each due seed's
        rows by its own generator; a seed not due draws nothing (its part holds whatever it held). The same
        tensors each time, overwritten."""
        self.flush()
        storage = self._tensors()
        batch = self.batch_size
        for seed, wanted in enumerate(due):
            if wanted:
                held = min(self.written[seed], self.size)
                if held == 0:
                    raise ValueError("the replay buffer is empty")
                drawn = (
                    (self.written[seed] - 1) % self.size
                    if self.latest
                    else self.generators[seed].integers(held, size=batch)
                )
                self._index[seed * batch : (seed + 1) * batch] = drawn + seed * self.size
        if self._views is None:
            index = torch.from_numpy(self._index)
            self._rows = {key: storage[key][index] for key in storage}
            # numpy's take costs a few microseconds, torch's index_select ten
            self._views = [(storage[key].numpy(), self._rows[key].numpy()) for key in storage]
            return self._rows
        index_np = self._index
        for source, rows in self._views:
            source.take(index_np, axis=0, out=rows)
        return self._rows

    def sample(self, due: Sequence[bool]) -> TensorDict:
        """A draw (`draw`) as a tensordict [K, B] in TorchRL's keys, with each next state's mask written out
        (what `SMDPQLoss` reads). The same tensordict object each time, overwritten."""
        self.draw(due)
        return self.batch

    @property
    def batch(self) -> TensorDict:
        """The last draw as a tensordict [K, B] (see `sample`)."""
        if self._batch is None:
            from tensordict import TensorDict  # only the reference backend and the tests read a tensordict

            self._rows["next_mask"] = self._masks[self._rows["mask"]]
            shaped = {
                key: tensor.view(self.count, self.batch_size, *tensor.shape[1:])
                for key, tensor in self._rows.items()
            }
            self._batch = TensorDict(
                {name: shaped[key] for name, key in _BATCH_KEYS}, batch_size=[self.count, self.batch_size]
            )
            return self._batch
        self._mask_array.take(self._rows["mask"].numpy(), axis=0, out=self._rows["next_mask"].numpy())
        return self._batch

    def state(self, seed: int) -> dict[str, Any]:
        """One seed's rows in storage order (masks written out), named as TorchRL's keys, with the number of
        transitions written (the writer's position) and its generator."""
        self.flush()
        held = min(self.written[seed], self.size)
        state: dict[str, Any] = {
            "stored": self.written[seed],
            "generator": generator_state(self.generators[seed]),
        }
        if held:
            storage = self._tensors()
            rows = slice(seed * self.size, seed * self.size + held)
            state["data"] = {name: storage[key][rows].clone() for name, key in _SAVED_KEYS}
            state["data"]["next.action_mask"] = self._masks[storage["mask"][rows]]
        return state

    def load_state(self, seed: int, state: dict[str, Any]) -> None:
        self.pending[seed] = []
        written = int(state["stored"])
        held = min(written, self.size)
        if held:
            data = state["data"]
            storage = self._tensors()
            rows = slice(seed * self.size, seed * self.size + held)
            for name, key in _SAVED_KEYS:
                storage[key][rows] = data[name]
            masks = data["next.action_mask"].numpy()
            storage["mask"][rows] = torch.tensor([self._intern(mask) for mask in masks], dtype=torch.long)
        self.written[seed] = written
        self.generators[seed] = generator_from(state["generator"])


_BATCH_KEYS = (
    (OBSERVATION, OBSERVATION),
    (ACTION, ACTION),
    (STEPS, STEPS),
    (REWARD, "reward"),
    (NEXT_OBSERVATION, "next_observation"),
    (NEXT_MASK, "next_mask"),
    (TERMINATED, "terminated"),
    (MASK_NUMBER, "mask"),
)
"""The loss's keys (TorchRL's) and the storage's tensors they are read from (the mask's number in the table
beside the mask, for the fused update)."""
_FUSED_KEYS = (
    ("observation", OBSERVATION),
    ("action", ACTION),
    ("steps", STEPS),
    ("reward", "reward"),
    ("next_observation", "next_observation"),
    ("mask_number", "mask"),
    ("terminated", "terminated"),
)
"""The fused update's names of the storage's tensors."""
_SAVED_KEYS = (
    ("observation", OBSERVATION),
    ("action", ACTION),
    ("steps_to_next_obs", STEPS),
    ("next.reward", "reward"),
    ("next.observation", "next_observation"),
    ("next.terminated", "terminated"),
)


def learning_rate(config: NeuralConfig, updates: int) -> float:
    """The learning rate of a seed's next update of a subtask after `updates` of them (`lr_schedule`)."""
    if config.lr_schedule == "constant":
        return config.lr
    ratio = config.lr_scale / (config.lr_scale + updates)
    return config.lr * (ratio if config.lr_power == 1.0 else ratio**config.lr_power)


def updates_owed(config: NeuralConfig, stored: int) -> int:
    """How many updates a subtask owes after storing `stored` transitions: one at every `update_every`-th, from
    the `learning_starts`-th on."""
    if stored < config.learning_starts:
        return 0
    every = config.update_every
    return stored // every - (config.learning_starts - 1) // every
