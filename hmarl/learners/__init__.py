"""Learners of the subtasks' joint-action values: the tabular reference (and, later, the neural variant)."""

from hmarl.learners.base import JointAction, Learner, SubtaskTransition
from hmarl.learners.tabular import AlphaSchedule, TabularConfig, TabularLearner

__all__ = ["AlphaSchedule", "JointAction", "Learner", "SubtaskTransition", "TabularConfig", "TabularLearner"]
