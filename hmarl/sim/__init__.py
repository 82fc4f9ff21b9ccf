"""The multimodal user simulation of the paper's section 3."""

from hmarl.sim.config import Question, SimConfig, load_sim_config
from hmarl.sim.quiz import QuizUserSimulator, UserProfile, UserTurn

__all__ = ["Question", "QuizUserSimulator", "SimConfig", "UserProfile", "UserTurn", "load_sim_config"]
