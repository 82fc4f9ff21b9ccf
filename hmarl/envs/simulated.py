"""`SimulatedEnv`: any dialogue domain with the user simulator of its simulator file, as a gymnasium environment.

The domain and the simulator file (docs/simulator-format.md) are loaded from their paths; the file's `quiz:`
extension, where it has one, makes the simulator the Quiz's (`hmarl.sim.make.make_simulator`). Everything the
environment does is `hmarl.envs.dialogue.DialogueEnv`'s.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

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
        sim_settings: keys of the simulator file laid over the file's (`hmarl.sim.config.load_sim_config`), a
            mistake in them named where they were given, `sim_given` (an experiment's `env.sim_settings`).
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
        sim_settings: Mapping[str, Any] | None = None,
        sim_given: str | None = None,
        render_mode: str | None = None,
    ) -> None:
        reading = reading or Reading()
        if simulator is None:
            if sim is None:
                raise ValueError("give a simulator file (sim) or a simulator object (simulator)")
            config = load_sim_config(sim, domain=load_domain(domain), settings=sim_settings, given=sim_given)
            simulator = make_simulator(config, reading)
        super().__init__(
            simulator, users=users, imitation=reading.imitation, user_seed=user_seed, render_mode=render_mode
        )
