"""`QuizEnv`: the Quiz dialogue of the paper as a gymnasium environment (`DialogueEnv` with the Quiz's files).

The domain (`configs/domains/quiz.yaml`) and its user simulator (`configs/sim/quiz_users.yaml`, `QuizUserSimulator`)
are loaded from their files; everything the environment does is `hmarl.envs.dialogue.DialogueEnv`'s.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hmarl.domain.loader import load_domain
from hmarl.envs.dialogue import DialogueEnv, RewardComponents, Simulator
from hmarl.paths import QUIZ_DOMAIN, QUIZ_USERS
from hmarl.sim.config import load_sim_config
from hmarl.sim.quiz import QuizUserSimulator
from hmarl.sim.readings import Reading, UserMode

__all__ = ["QuizEnv", "RewardComponents"]


class QuizEnv(DialogueEnv):
    """The Quiz domain with its user simulator.

    Args:
        domain: path of the domain file (default: the shipped Quiz domain).
        sim: path of the simulator file (default: the shipped Quiz users).
        simulator: a simulator object to use instead of `sim` (for scripted users in tests).
        users: `fixed` keeps one user so that a learner can adapt to it, as in the paper; `per_episode` meets
            a new user every episode.
        reading: the simulator's and the reward's open choices (`hmarl.sim.readings`; default: the default
            reading). With `simulator` given, only its `imitation` is used: the simulator has its own.
        user_seed: with `fixed`, the seed that draws the user, apart from the dialogues' randomness.
    """

    def __init__(
        self,
        *,
        domain: str | Path = QUIZ_DOMAIN,
        sim: str | Path = QUIZ_USERS,
        simulator: Simulator | None = None,
        users: UserMode = "fixed",
        reading: Reading | None = None,
        user_seed: int | np.random.SeedSequence | None = None,
        render_mode: str | None = None,
    ) -> None:
        reading = reading or Reading()
        if simulator is None:
            simulator = QuizUserSimulator(load_sim_config(sim, domain=load_domain(domain)), reading)
        super().__init__(
            simulator, users=users, imitation=reading.imitation, user_seed=user_seed, render_mode=render_mode
        )
