"""Gymnasium environments over hmarl domains."""

from hmarl.envs.quiz import QuizEnv, RewardComponents

__all__ = ["QuizEnv", "RewardComponents"]
