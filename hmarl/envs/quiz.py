"""`QuizEnv`: the Quiz dialogue of the paper as a gymnasium environment (`SimulatedEnv` with the Quiz's files).

The domain (`configs/domains/quiz.yaml`) and its user simulator (`configs/sim/quiz_users.yaml`, whose `quiz:`
extension makes it a `QuizUserSimulator`) are loaded from their files; everything the environment does is
`hmarl.envs.dialogue.DialogueEnv`'s.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hmarl.envs.dialogue import RewardComponents
from hmarl.envs.simulated import SimulatedEnv
from hmarl.paths import QUIZ_DOMAIN, QUIZ_USERS

__all__ = ["QuizEnv", "RewardComponents"]


class QuizEnv(SimulatedEnv):
    """The Quiz domain with its user simulator: `SimulatedEnv`, whose arguments it takes, with the shipped Quiz
    domain and Quiz users as the default `domain` and `sim`."""

    def __init__(
        self, *, domain: str | Path = QUIZ_DOMAIN, sim: str | Path = QUIZ_USERS, **options: Any
    ) -> None:
        super().__init__(domain=domain, sim=sim, **options)
