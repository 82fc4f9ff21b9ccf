"""The simulator a simulator file asks for."""

from __future__ import annotations

from hmarl.sim.config import SimConfig
from hmarl.sim.quiz import QuizUserSimulator
from hmarl.sim.readings import Reading
from hmarl.sim.users import UserSimulator


def make_simulator(config: SimConfig, reading: Reading | None = None) -> UserSimulator:
    """The Quiz's simulator where the file has the `quiz:` extension, else the core's."""
    if config.quiz is not None:
        return QuizUserSimulator(config, reading)
    return UserSimulator(config, reading)
