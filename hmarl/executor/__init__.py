"""The executor layer: HSMQ-learning's control loop as a rollout that yields, and the learner contract it asks
of whoever chooses (`contract`); `turns`, one dialogue turn by turn (the paper's Table 2)."""

from hmarl.executor.contract import Learner, Policy, SubtaskTransition, UpdateStats
from hmarl.executor.rollout import EpisodeStats, Executor, LearningSummary, Observer, Rollout, Step

__all__ = [
    "EpisodeStats",
    "Executor",
    "Learner",
    "LearningSummary",
    "Observer",
    "Policy",
    "Rollout",
    "Step",
    "SubtaskTransition",
    "UpdateStats",
]
