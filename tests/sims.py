"""The parts of the Quiz's simulator file that a test of the Quiz needs, typed as present."""

from __future__ import annotations

from hmarl.sim.config import QuizExtension, SimConfig


def quiz_of(config: SimConfig) -> QuizExtension:
    assert config.quiz is not None, f"{config.file} has no quiz: section"
    return config.quiz


def intuitive_of(config: SimConfig) -> tuple[int, ...]:
    assert config.intuitive_gestures is not None, f"{config.file} names no intuitive gestures"
    return config.intuitive_gestures
