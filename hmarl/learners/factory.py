"""`make_learner`: the learner an experiment's `agent` settings describe, tabular or neural; `group_learners`:
K of them (one per seed) updated in batches; `stamp`: what a saved learner was trained under."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Protocol

from hmarl.domain.spec import Domain, Subtask
from hmarl.learners.base import Learner, UpdateStats
from hmarl.learners.neural_config import NeuralConfig
from hmarl.learners.tabular import FactoredTabularLearner, TabularConfig, TabularLearner

if TYPE_CHECKING:
    from hmarl.config import AgentConfig, ExperimentConfig


def make_learner(
    domain: Domain,
    config: ExperimentConfig | AgentConfig | TabularConfig | NeuralConfig,
    *,
    seed: int | None = None,
) -> Learner:
    """A fresh learner for `domain`: from an experiment (its agent, seeded by its train seed unless `seed` is
    given), from its `agent` settings (which pick the kind), or from one learner's own settings."""
    settings: Any = config
    if hasattr(settings, "agent"):
        seed = settings.train.seed if seed is None else seed
        settings = settings.agent
    if hasattr(settings, "learner"):
        settings = settings.learner
    if isinstance(settings, TabularConfig):
        if settings.head == "factored":
            return FactoredTabularLearner(domain, settings)
        return TabularLearner(domain, settings)
    if isinstance(settings, NeuralConfig):
        from hmarl.learners.neural import NeuralLearner

        return NeuralLearner(domain, settings, seed=0 if seed is None else seed)
    raise TypeError(f"no learner is configured by {type(config).__name__}")


def stamp(config: ExperimentConfig) -> dict[str, Any]:
    """What a saved learner must have been trained under to be used with `config`: its domain, its kind, and
    which gestures it was allowed (a joint table is no verbal-only one)."""
    from hmarl.domain.loader import load_domain

    agent = config.agent
    return {
        "domain": load_domain(config.env.domain).name,
        "kind": agent.kind,
        "nonverbal": agent.nonverbal,
        "handcoded": None if agent.handcoded is None else agent.handcoded.name,
    }


class LearnerGroup(Protocol):
    """Learners of one configuration, one per seed, run in lock-step, whose updates are made in batches: after
    every learner has learnt from its primitive step (`learn`, then `end_step`), `update` makes the updates they
    owe; per learner, what each update measured."""

    def update(self) -> list[list[tuple[Subtask, UpdateStats]]]: ...


def group_learners(learners: Sequence[Learner]) -> LearnerGroup | None:
    """The learners as a group that updates them in batches, or None if they learn alone (tables, networks
    without replay): each then learns in its own `learn` and `end_step`."""
    from hmarl.learners.neural import NeuralGroup, NeuralLearner

    neural = [learner for learner in learners if isinstance(learner, NeuralLearner)]
    if len(neural) != len(learners) or not neural[0].config.replay:
        return None
    return NeuralGroup(neural)
