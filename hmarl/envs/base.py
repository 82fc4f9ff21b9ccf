"""What the executor and the hierarchy adapters need of a world: `PrimitiveEnv`, which every world is."""

from __future__ import annotations

from typing import Any, Protocol

from hmarl.domain.conditions import State
from hmarl.domain.spec import Domain


class PrimitiveEnv(Protocol):
    """A world whose full state is the domain's: `DialogueEnv` (and `QuizEnv`) and `BoundEnv` are one."""

    domain: Domain
    state: State

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]: ...

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]: ...

    def reset_to(self, state: State) -> Any:
        """Start an episode in the full state `state`."""
        ...
