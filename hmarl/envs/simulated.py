"""`SimulatedEnv`: any dialogue domain with the user simulator of its simulator file, as a gymnasium environment.

The domain and the simulator file (docs/simulator-format.md) are loaded from their paths; the file's `quiz:`
extension, where it has one, makes the simulator the Quiz's (`hmarl.sim.make.make_simulator`). Everything the
environment does is `hmarl.envs.dialogue.DialogueEnv`'s.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hmarl.domain.loader import load_domain
from hmarl.envs.dialogue import DialogueEnv, Simulator
from hmarl.sim.config import load_sim_config
from hmarl.sim.make import make_simulator
from hmarl.sim.readings import Reading, UserMode


class SimulatedEnv(DialogueEnv):
    """A dialogue domain with its user simulator.

    Args:
        domain: path of the domain file.
        sim: path of the simulator file, validated against the domain.
        simulator: a simulator object to use instead of `sim` (for scripted users in tests).
        users: `fixed` keeps one user so that a learner can adapt to it, as in the paper; `per_episode` meets
            a new user every episode.
        reading: the simulator's and the reward's open choices (`hmarl.sim.readings`; default: the default
            reading). With `simulator` given, only its `imitation` is used: the simulator has its own.
        user_seed: the seed of the stream that draws the user (`fixed`) or each episode's user (`per_episode`),
            apart from the dialogues' randomness, so two learners of one seed meet the same users in the same
            order however differently their dialogues go. Without it the user comes from the dialogues' stream.
    """

    def __init__(
        self,
        *,
        domain: str | Path,
        sim: str | Path | None = None,
        simulator: Simulator | None = None,
        users: UserMode = "fixed",
        reading: Reading | None = None,
        user_seed: int | np.random.SeedSequence | None = None,
        render_mode: str | None = None,
    ) -> None:
        reading = reading or Reading()
        if simulator is None:
            if sim is None:
                raise ValueError("give a simulator file (sim) or a simulator object (simulator)")
            simulator = make_simulator(load_sim_config(sim, domain=load_domain(domain)), reading)
        super().__init__(
            simulator, users=users, imitation=reading.imitation, user_seed=user_seed, render_mode=render_mode
        )
