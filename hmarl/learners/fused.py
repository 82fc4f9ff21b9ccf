"""The stack's update written out: forward, SMDP target, the loss's gradient, clipping, the optimiser and the
target's average, in numpy, with no autograd graph: the `fused` backend of `hmarl.learners.stacked`, the
default.

A subtask's network is small (the Quiz root's is 46-64-63): its update at batch 64 is a few MFLOP, and the
autograd path (`SMDPQLoss`, `backward`, the stack's Adam) pays instead for dispatching about a hundred small
torch operations. The same maths written out needs about thirty array operations, each far cheaper in numpy:
`scripts/bench.py` measures both backends side by side (`update fused` against `update autograd` and a plain
PyTorch loop).

For the stacked rows [K, P] of `hmarl.learners.stacked.SubtaskStack` and a batch [K, B] of each seed's replay,
in five steps (`FusedUpdate.update`):

    target      y = R + gamma**tau (1 - terminal) max_{a' allowed in s'} Q_target(s', a'), the max taken over
                each next state's allowed joint actions only (a few dozen of the Quiz root's 860), not over
                the masked grid: the same values, so the same max, exactly
    forward     h_0 = code(s) W_0 + b_0,  h_l = relu(h_{l-1}) W_l^T + b_l   (the heads: the last h)
    loss        mean over the batch of l(Q(s, a) - y), l2 (d**2 / 2) or Huber (delta 1), summed over seeds,
                where Q(s, a) sums the head outputs a reads (each stream's action in its head, Q_v and Q_nv;
                the pair's output for the joint head) and the low-rank interaction U[v] . W[nv]
    gradient    dL/dQ(s, a) = l'(d) / B, into the head outputs Q(s, a) read, then back through each layer:
                dW_l = dh_l^T relu(h_{l-1}), db_l = sum over the batch, dh_{l-1} = (dh_l W_l) [h_{l-1} > 0]
    step        the gradient's norm clipped per seed, Adam's (or SGD's) step, the soft target's Polyak average

Every row is its own seed: no operation mixes rows, so a seed's numbers are the same alone or in a stack. The
reference is the autograd backend (`backend: autograd`), which the tests hold this one to, update for update.
Plain SGD on a sparse code (the table-equivalent network, `NetworkShape.sparse`) stays on the reference.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from typing import TYPE_CHECKING, NamedTuple, Protocol

import numpy as np

from hmarl.learners.backend import Rows
from hmarl.learners.networks import OneHotLinear, SubtaskQNetwork
from hmarl.learners.neural_config import NeuralConfig
from hmarl.learners.replay import FUSED_KEYS, StackedReplay

if TYPE_CHECKING:
    import torch

ADAM_BETAS = (0.9, 0.999)
ADAM_EPS = 1e-8
"""torch.optim.Adam's defaults."""


class Layer(Protocol):
    """Where one layer's weight and bias lie in a row of the stack (`hmarl.learners.stacked`'s layout)."""

    @property
    def weight(self) -> slice: ...

    @property
    def weight_shape(self) -> tuple[int, ...]: ...

    @property
    def bias(self) -> slice | None: ...


class Pass(NamedTuple):
    """A forward pass over a batch: the layers' weights it ran on, the heads [K, B, O], each later layer's
    input (after its ReLU), the code's positions [K, B, I] and the code [K, B, D] where it is dense."""

    weights: list[tuple[np.ndarray, np.ndarray | None]]
    heads: np.ndarray
    inputs: list[np.ndarray]
    columns: np.ndarray
    code: np.ndarray


class FusedUpdate:
    """One subtask stack's update in numpy (see the module docstring), on views of the stack's tensors: the
    `hmarl.learners.stacked.UpdateBackend` named `fused`.

    Args:
        config: the learners' settings.
        network: one seed's network (its shape, code offsets and inputs).
        layers: where each layer lies in a row of the stack, in order.
        replay: the stack's replay, whose draws it reads and whose table of masks the batches name.
    """

    name = "fused"

    def __init__(
        self, config: NeuralConfig, network: SubtaskQNetwork, layers: Sequence[Layer], replay: StackedReplay
    ) -> None:
        shape = network.shape
        self.config = config
        self.layers = layers
        self.replay = replay
        self.verbal, self.nonverbal, self.rank, self.head = (
            shape.verbal,
            shape.nonverbal,
            shape.rank,
            shape.head,
        )
        self.outputs = shape.outputs
        self.offsets = network.offsets.numpy()
        self.inputs = network.inputs
        self.dense = self.inputs <= OneHotLinear.dense_limit
        self.dtype = np.dtype(str(shape.dtype).removeprefix("torch."))
        self._views: dict[Hashable, list[tuple[np.ndarray, np.ndarray | None]]] = {}
        """Layer views of the arrays that persist (`_weights`), by their role."""
        self._gradients: dict[tuple[int, ...], np.ndarray] = {}
        self._bases: dict[tuple[int, int, int], np.ndarray] = {}
        """By (seeds, batch, width), each row's first position in a flat [K, B, width] array."""
        self._table: tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        """For the masks seen so far (their number): each mask's allowed joint actions, padded to the longest
        (as the head outputs each reads, `_reads`), and where the padding is."""
        self._batch: dict[str, np.ndarray] | None = None
        """The replay's drawn rows as the update reads them, [K, B] numpy views made once."""
        self._own: list[np.ndarray | None] = []
        """The stack's own tensors (flat, target, Adam's moments) as numpy views, made once."""

    def draw(self, due: Sequence[bool]) -> dict[str, np.ndarray]:
        """A draw of the replay (`StackedReplay.draw`) as this update reads it: its rows as [K, B] numpy
        views, made once (every draw overwrites the same rows)."""
        drawn = self.replay.draw(due)
        if self._batch is None:
            seeds, batch = self.replay.count, self.replay.batch_size
            self._batch = {
                name: drawn[key].numpy().reshape(seeds, batch, *drawn[key].shape[1:])
                for name, key in FUSED_KEYS
            }
        return self._batch

    def gather(self, batch: dict[str, np.ndarray], seeds: Sequence[int]) -> dict[str, np.ndarray]:
        return {name: array[list(seeds)] for name, array in batch.items()}

    def learn(self, rows: Rows[torch.Tensor], batch: dict[str, np.ndarray]) -> list[list[float]]:
        """The update of `rows` in place, on numpy views of their tensors (`update`)."""
        tensors = (rows.flat, rows.target, rows.exp_avg, rows.exp_avg_sq)
        if rows.whole and not self._own:
            self._own = [None if t is None else t.detach().numpy() for t in tensors]
        views = self._own if rows.whole else [None if t is None else t.detach().numpy() for t in tensors]
        flat, target, exp_avg, exp_avg_sq = views
        assert flat is not None and exp_avg is not None and exp_avg_sq is not None
        arrays = Rows(
            flat,
            target,
            exp_avg,
            exp_avg_sq,
            rows.seeds,
            rows.rates,
            rows.step_sizes,
            rows.corrections,
            rows.whole,
        )
        result: list[list[float]] = self.update(self.replay.masks, arrays, batch).tolist()
        return result

    def _weights(
        self, rows_KP: np.ndarray, role: Hashable | None = None
    ) -> list[tuple[np.ndarray, np.ndarray | None]]:
        """Each layer's weight and bias as views of the rows; made once for rows that persist, which `role`
        names (the stack's own network and target, a gradient array by its shape)."""
        known = None if role is None else self._views.get(role)
        if known is not None:
            return known
        seeds = rows_KP.shape[0]
        views = [
            (
                rows_KP[:, layer.weight].reshape(seeds, *layer.weight_shape),
                None if layer.bias is None else rows_KP[:, layer.bias].reshape(seeds, 1, -1),
            )
            for layer in self.layers
        ]
        if role is not None:
            self._views[role] = views
        return views

    def _gradient_array(self, shape: tuple[int, ...]) -> np.ndarray:
        """The gradient's array [K, P], one per stack size, reused (every entry is written by each update)."""
        gradient = self._gradients.get(shape)
        if gradient is None:
            gradient = self._gradients[shape] = np.empty(shape, dtype=self.dtype)
        return gradient

    def _code(self, observation_KBI: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The hot positions [K, B, I] of each state's one-hot code, and the code [K, B, D] where it is
        dense."""
        seeds, batch, _ = observation_KBI.shape
        columns_KBI = observation_KBI + self.offsets
        if not self.dense:
            return columns_KBI, columns_KBI
        code_KBD = np.zeros((seeds, batch, self.inputs), dtype=self.dtype)
        code_KBD.reshape(-1)[(columns_KBI + self._base(seeds, batch, self.inputs)).reshape(-1)] = 1.0
        return columns_KBI, code_KBD

    def _base(self, seeds: int, batch: int, width: int) -> np.ndarray:
        """Each row's first position [K, B, 1] in a flat [K, B, width] array."""
        base = self._bases.get((seeds, batch, width))
        if base is None:
            base = np.arange(seeds * batch).reshape(seeds, batch, 1) * width
            self._bases[(seeds, batch, width)] = base
        return base

    def _reads(self, action: np.ndarray) -> np.ndarray:
        """The head outputs that each joint action (its position in the flattened grid) reads, one per head
        along a new last axis: the joint head's own output, or each stream's action in its head (Q_v's,
        Q_nv's)."""
        if self.head == "joint":
            return action[..., None]
        verbal, nonverbal = np.divmod(action, self.nonverbal)
        return np.stack([verbal, self.verbal + nonverbal], axis=-1)

    def _pairs(self, masks: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The table of `_table` for the masks [M, A] (made again when masks were added), and each mask's
        count."""
        if self._table is None or self._table[0] != len(masks):
            counts = masks.sum(axis=1)
            width = max(1, int(counts.max()))
            allowed = np.zeros((len(masks), width), dtype=np.int64)
            padding = np.ones((len(masks), width), dtype=bool)
            for number, mask in enumerate(masks):
                found = np.flatnonzero(mask)
                allowed[number, : len(found)] = found
                padding[number, : len(found)] = False
            self._table = (len(masks), np.moveaxis(self._reads(allowed), -1, 0), allowed, padding, counts)
        return self._table[1], self._table[2], self._table[3], self._table[4]

    def _next_max(self, heads_KBO: np.ndarray, masks: np.ndarray, numbers_KB: np.ndarray) -> np.ndarray:
        """max over the allowed joint actions of each row's next state of Q(s', a') [K, B] (-inf where none
        is)."""
        seeds, batch, outputs = heads_KBO.shape
        positions, allowed, padding, counts = self._pairs(masks)
        # the table's widest rows (every action: number 0) are rare
        width = max(1, int(counts[numbers_KB].max()))
        positions, allowed, padding = positions[:, :, :width], allowed[:, :width], padding[:, :width]
        flat = heads_KBO.reshape(-1)
        base = self._base(seeds, batch, outputs)
        q_KBW = flat[positions[0][numbers_KB] + base]
        for head in positions[1:]:
            q_KBW = q_KBW + flat[head[numbers_KB] + base]
        if self.head == "factored_lowrank":
            v, n, rank = self.verbal, self.nonverbal, self.rank
            verbal, nonverbal = np.divmod(allowed[numbers_KB], n)
            ranks = np.arange(rank)
            u = flat[(v + n + verbal[..., None] * rank + ranks) + base[..., None]]
            w = flat[(v + n + v * rank + nonverbal[..., None] * rank + ranks) + base[..., None]]
            q_KBW = q_KBW + (u * w).sum(axis=3)
        np.copyto(q_KBW, -np.inf, where=padding[numbers_KB])
        best: np.ndarray = q_KBW.max(axis=2)
        return best

    def _forward(
        self, weights: list[tuple[np.ndarray, np.ndarray | None]], observation_KBI: np.ndarray
    ) -> Pass:
        """The forward pass of the networks whose layers are `weights` over a batch (`Pass`)."""
        columns_KBI, code_KBD = self._code(observation_KBI)
        (weight, bias), *rest = weights
        if self.dense:
            out = code_KBD @ weight
        else:
            rows = np.arange(weight.shape[0])[:, None, None]
            out = weight[rows, columns_KBI].sum(axis=2)
        if bias is not None:
            out += bias
        inputs: list[np.ndarray] = []
        for weight, bias in rest:
            np.maximum(out, 0.0, out=out)
            inputs.append(out)
            out = out @ weight.transpose(0, 2, 1)
            if bias is not None:
                out += bias
        return Pass(weights, out, inputs, columns_KBI, code_KBD)

    def update(self, masks: np.ndarray, arrays: Rows[np.ndarray], batch: dict[str, np.ndarray]) -> np.ndarray:
        """One update of every row of `arrays`, in place, in the five steps of the module docstring; per row,
        the mean loss over its batch, its mean absolute TD error and its mean Q(s, a) ([3, K]). `masks` is the
        replay's table of masks, which the batch's `mask_number` names."""
        own = "network" if arrays.whole else None
        bootstrap = self._weights(arrays.target, own and "target") if arrays.target is not None else None
        online = self._forward(self._weights(arrays.flat, own), batch["observation"])
        target_KB = self._target(masks, online.weights if bootstrap is None else bootstrap, batch)
        slope_KB, measured, interaction = self._loss(online.heads, batch["action"], target_KB)
        self._step(arrays, self._gradient(arrays.flat.shape, online, batch["action"], slope_KB, interaction))
        return measured

    def _target(
        self,
        masks: np.ndarray,
        bootstrap: list[tuple[np.ndarray, np.ndarray | None]],
        batch: dict[str, np.ndarray],
    ) -> np.ndarray:
        """y = R + gamma**tau (1 - terminal) max_{a' allowed in s'} Q(s', a'), from the layers `bootstrap`
        (the target network's, or the network's own without one) [K, B]."""
        next_heads = self._forward(bootstrap, batch["next_observation"]).heads
        next_q = self._next_max(next_heads, masks, batch["mask_number"])
        terminal = batch["terminated"]
        next_q[terminal] = 0.0
        target_KB: np.ndarray = (
            batch["reward"] + self.config.gamma ** batch["steps"].astype(self.dtype) * (1 - terminal) * next_q
        )
        return target_KB

    def _loss(
        self, heads_KBO: np.ndarray, action_KB: np.ndarray, target_KB: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, ...] | None]:
        """Q(s, a) from the heads each action reads (`_reads`, and the low-rank interaction U[v] . W[nv]), the
        loss and its slope dL/dQ(s, a) = l'(d) / B [K, B]; what is measured per row [3, K]; the interaction's
        positions and factors, which its gradient needs."""
        seeds, batch_size = action_KB.shape
        k_idx, b_idx = np.arange(seeds)[:, None], np.arange(batch_size)[None, :]
        reads = self._reads(action_KB)
        q_KB = heads_KBO[k_idx, b_idx, reads[..., 0]]
        for head in range(1, reads.shape[-1]):
            q_KB = q_KB + heads_KBO[k_idx, b_idx, reads[..., head]]
        interaction = None
        if self.head == "factored_lowrank":
            v, n, rank = self.verbal, self.nonverbal, self.rank
            verbal, nonverbal = np.divmod(action_KB, n)
            u_positions = v + n + verbal[:, :, None] * rank + np.arange(rank)
            w_positions = v + n + v * rank + nonverbal[:, :, None] * rank + np.arange(rank)
            u_KBR = np.take_along_axis(heads_KBO, u_positions, axis=2)
            w_KBR = np.take_along_axis(heads_KBO, w_positions, axis=2)
            q_KB = q_KB + (u_KBR * w_KBR).sum(axis=2)
            interaction = (u_positions, w_positions, u_KBR, w_KBR)
        error_KB = q_KB - target_KB
        absolute = np.abs(error_KB)
        if self.config.loss == "l2":
            per_sample = 0.5 * error_KB * error_KB
            slope_KB = error_KB / batch_size
        else:
            per_sample = np.where(absolute < 1.0, 0.5 * error_KB * error_KB, absolute - 0.5)
            slope_KB = np.clip(error_KB, -1.0, 1.0) / batch_size
        measured = np.empty((3, seeds), dtype=self.dtype)  # np.mean's sum then division, without its wrapper
        np.add.reduce(per_sample, axis=1, out=measured[0])
        np.add.reduce(absolute, axis=1, out=measured[1])
        np.add.reduce(q_KB, axis=1, out=measured[2])
        measured /= batch_size
        return slope_KB, measured, interaction

    def _gradient(
        self,
        shape: tuple[int, ...],
        online: Pass,
        action_KB: np.ndarray,
        slope_KB: np.ndarray,
        interaction: tuple[np.ndarray, ...] | None,
    ) -> np.ndarray:
        """The loss's gradient [K, P]: the slope into the head outputs Q(s, a) read, then back through the
        layers of the online network's pass."""
        weights, heads_KBO, inputs = online.weights, online.heads, online.inputs
        seeds, batch_size = action_KB.shape
        k_idx, b_idx = np.arange(seeds)[:, None], np.arange(batch_size)[None, :]
        out_KBO = np.zeros_like(heads_KBO)
        reads = self._reads(action_KB)
        for head in range(reads.shape[-1]):
            out_KBO[k_idx, b_idx, reads[..., head]] = slope_KB
        if interaction is not None:
            u_positions, w_positions, u_KBR, w_KBR = interaction
            np.put_along_axis(out_KBO, u_positions, slope_KB[:, :, None] * w_KBR, axis=2)
            np.put_along_axis(out_KBO, w_positions, slope_KB[:, :, None] * u_KBR, axis=2)
        gradient_KP = self._gradient_array(shape)
        gradients = self._weights(gradient_KP, ("gradient", shape))
        for number in range(len(weights) - 1, 0, -1):
            (weight, _), (weight_gradient, bias_gradient) = weights[number], gradients[number]
            below = inputs[number - 1]
            np.matmul(out_KBO.transpose(0, 2, 1), below, out=weight_gradient)
            if bias_gradient is not None:
                out_KBO.sum(axis=1, keepdims=True, out=bias_gradient)
            out_KBO = out_KBO @ weight
            out_KBO *= below > 0.0
        weight_gradient, bias_gradient = gradients[0]
        if self.dense:
            np.matmul(online.code.transpose(0, 2, 1), out_KBO, out=weight_gradient)
        else:
            weight_gradient[...] = 0.0
            rows = np.arange(seeds)[:, None, None]
            np.add.at(weight_gradient, (rows, online.columns), out_KBO[:, :, None, :])
        if bias_gradient is not None:
            out_KBO.sum(axis=1, keepdims=True, out=bias_gradient)
        return gradient_KP

    def _step(self, arrays: Rows[np.ndarray], gradient_KP: np.ndarray) -> None:
        """The gradient's norm clipped per row, Adam's (or SGD's) step, the soft target's Polyak average."""
        flat_KP, target_KP, exp_avg_KP, exp_avg_sq_KP = (
            arrays.flat,
            arrays.target,
            arrays.exp_avg,
            arrays.exp_avg_sq,
        )
        config = self.config
        if config.grad_clip is not None:
            norm_K1 = np.sqrt(np.einsum("kp,kp->k", gradient_KP, gradient_KP))[:, None]
            gradient_KP *= np.minimum(config.grad_clip / (norm_K1 + 1e-6), 1.0)
        if config.optimizer == "adam":
            beta1, beta2 = ADAM_BETAS
            _lerp(exp_avg_KP, gradient_KP, 1 - beta1)
            exp_avg_sq_KP *= beta2
            exp_avg_sq_KP += gradient_KP * gradient_KP * (1 - beta2)
            numbers = np.array([arrays.step_sizes, arrays.corrections], dtype=self.dtype)[:, :, None]
            denominator_KP = np.sqrt(exp_avg_sq_KP) / numbers[1]
            denominator_KP += ADAM_EPS
            flat_KP -= exp_avg_KP * numbers[0] / denominator_KP
        else:
            flat_KP -= gradient_KP * np.array(arrays.rates, dtype=self.dtype)[:, None]
        if target_KP is not None and config.target == "soft":
            _lerp(target_KP, flat_KP, config.target_rate)


def _lerp(start: np.ndarray, end: np.ndarray, weight: float) -> None:
    """start moved `weight` of the way to `end`, in place, with torch.lerp's formulas (one from each end)."""
    if weight < 0.5:
        start += (end - start) * weight
    else:
        start[...] = end - (end - start) * (1.0 - weight)
