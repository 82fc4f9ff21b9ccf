"""Random numbers drawn from a generator in blocks: one numpy call per block instead of one per number.

A simulated user turn needs half a dozen numbers; numpy's per-call overhead would then cost more than the
simulation itself. `Draws` takes them from the generator it is bound to, a block at a time, so the same
generator (the same seed) still gives the same numbers in the same order, bit for bit.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


class Draws:
    """Uniform numbers in [0, 1) and Beta(alpha, beta) numbers, for a few fixed parameter pairs."""

    __slots__ = ("_beta", "_betas", "_block", "_i", "_rng", "_u")

    def __init__(self, beta_parameters: Sequence[tuple[float, float]], *, block: int = 512) -> None:
        self._block = block
        self._betas = tuple(beta_parameters)
        self._rng: np.random.Generator | None = None
        self._u: list[float] = []
        self._i = 0
        self._beta: list[list[float]] = [[] for _ in self._betas]

    def bind(self, rng: np.random.Generator) -> None:
        """Draw from `rng` from now on (a no-op while it is the generator already bound)."""
        if rng is not self._rng:
            self._rng = rng
            self._u, self._i = [], 0
            self._beta = [[] for _ in self._betas]

    def state_dict(self) -> dict[str, Any]:
        """The numbers drawn ahead and not used yet (the bound generator's own state is its owner's)."""
        return {"uniform": self._u[self._i :], "beta": [list(stock) for stock in self._beta]}

    def load_state_dict(self, state: dict[str, Any], rng: np.random.Generator) -> None:
        """Continue as the saved `Draws` would have: bound to `rng`, with the numbers it had drawn ahead."""
        self._rng = rng
        self._u, self._i = [float(x) for x in state["uniform"]], 0
        self._beta = [[float(x) for x in stock] for stock in state["beta"]]
        if len(self._beta) != len(self._betas):
            raise ValueError(f"saved draws for {len(self._beta)} Beta distributions, not {len(self._betas)}")

    def uniform(self) -> float:
        i = self._i
        if i == len(self._u):
            assert self._rng is not None, "bind a generator first"
            self._u, i = self._rng.random(self._block).tolist(), 0
        self._i = i + 1
        return self._u[i]

    def below(self, n: int) -> int:
        """A whole number uniformly in [0, n)."""
        return min(int(self.uniform() * n), n - 1)

    def beta(self, which: int) -> float:
        """A Beta number with the `which`-th parameter pair."""
        stock = self._beta[which]
        if not stock:
            assert self._rng is not None, "bind a generator first"
            alpha, beta = self._betas[which]
            stock.extend(reversed(self._rng.beta(alpha, beta, self._block).tolist()))
        return stock.pop()
