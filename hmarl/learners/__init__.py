"""Learners of the subtasks' joint-action values: the exact tabular reference and the neural variant.

`make_learner` builds either from its settings; nothing else needs to name a learner class. `NeuralLearner`
(which imports torch) is loaded on first use, so that tabular work starts without it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from hmarl.domain.spec import AllowedActions, JointAction
from hmarl.executor.contract import Learner, Policy, SubtaskTransition, UpdateStats
from hmarl.learners.base import smdp_target
from hmarl.learners.factory import LearnerGroup, group_learners, make_learner
from hmarl.learners.neural_config import NeuralConfig
from hmarl.learners.tabular import AlphaSchedule, FactoredTabularLearner, TabularConfig, TabularLearner

if TYPE_CHECKING:
    from hmarl.learners.neural import NeuralLearner

__all__ = [
    "AllowedActions",
    "AlphaSchedule",
    "FactoredTabularLearner",
    "JointAction",
    "Learner",
    "LearnerGroup",
    "NeuralConfig",
    "NeuralLearner",
    "Policy",
    "SubtaskTransition",
    "TabularConfig",
    "TabularLearner",
    "UpdateStats",
    "group_learners",
    "make_learner",
    "smdp_target",
]


def __getattr__(name: str) -> Any:
    if name == "NeuralLearner":
        from hmarl.learners.neural import NeuralLearner

        return NeuralLearner
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
