"""`QuizEnv`: the Quiz dialogue of the paper as a gymnasium environment (`SimulatedEnv` with the Quiz's
files).

The domain (`configs/domains/quiz.yaml`) and its user simulator (`configs/sim/quiz_users.yaml`, whose `quiz:`
extension makes it a `QuizUserSimulator`) are read from their files, each once; everything the environment
does is `hmarl.envs.dialogue.DialogueEnv`'s.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hmarl.domain.loader import load_domain
from hmarl.envs.dialogue import RewardComponents
from hmarl.envs.simulated import SimulatedEnv
from hmarl.paths import QUIZ_DOMAIN, QUIZ_USERS
from hmarl.sim.config import load_sim_config

__all__ = ["QuizEnv", "RewardComponents"]


class QuizEnv(SimulatedEnv):
    """The Quiz domain with its user simulator: `SimulatedEnv`, whose options it takes, from the files
    `domain` and `sim` (by default the shipped Quiz domain and Quiz users), with `sim_settings` laid over the
    simulator file's keys (`hmarl.sim.config.load_sim_config`)."""

    def __init__(
        self,
        *,
        domain: str | Path = QUIZ_DOMAIN,
        sim: str | Path = QUIZ_USERS,
        sim_settings: Mapping[str, Any] | None = None,
        **options: Any,
    ) -> None:
        read = load_domain(domain)
        super().__init__(read, load_sim_config(sim, domain=read, settings=sim_settings), **options)
