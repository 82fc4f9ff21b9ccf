"""`SimulatedEnv`: any dialogue domain with the user simulator of its simulator file, as a gymnasium
environment.

It takes the domain and the simulator file as read (`hmarl.domain.loader.load_domain`,
`hmarl.sim.config.load_sim_config`); the file's `quiz:` extension, where it has one, makes the simulator the
Quiz's (`hmarl.sim.make.make_simulator`). Everything the environment does is
`hmarl.envs.dialogue.DialogueEnv`'s.
"""

from __future__ import annotations

import numpy as np

from hmarl.domain.spec import Domain
from hmarl.envs.dialogue import DialogueEnv
from hmarl.sim.config import SimConfig
from hmarl.sim.make import make_simulator
from hmarl.sim.readings import Reading, UserMode


class SimulatedEnv(DialogueEnv):
    """A dialogue domain with its user simulator.

    Args:
        domain: the domain.
        sim: its simulator file, read against `domain`.
        users: `fixed` keeps one user so that a learner can adapt to it, as in the paper; `per_episode` meets
            a new user every episode.
        reading: the simulator's and the reward's open choices (`hmarl.sim.readings`; default: the default
            reading).
        user_seed: the seed of the stream that draws the user (`fixed`) or each episode's user
            (`per_episode`), apart from the dialogues' randomness, so two learners of one seed meet the same
            users in the same order however differently their dialogues go. Without it the user comes from
            the dialogues' stream.
    """

    def __init__(
        self,
        domain: Domain,
        sim: SimConfig,
        *,
        users: UserMode = "fixed",
        reading: Reading | None = None,
        user_seed: int | np.random.SeedSequence | None = None,
        render_mode: str | None = None,
    ) -> None:
        if sim.domain is not domain:
            raise ValueError(
                f"the simulator file {sim.file} was read against another domain than {domain.file}"
            )
        reading = reading or Reading()
        super().__init__(
            make_simulator(sim, reading),
            users=users,
            imitation=reading.imitation,
            user_seed=user_seed,
            render_mode=render_mode,
        )
