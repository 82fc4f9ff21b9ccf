"""Gymnasium environments over hmarl domains."""

from hmarl.envs.factory import make_env
from hmarl.envs.quiz import QuizEnv, RewardComponents

__all__ = ["QuizEnv", "RewardComponents", "make_env"]
