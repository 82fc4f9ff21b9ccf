"""The environments layer, in two parts.

- Worlds, over a domain file: `dialogue` (any dialogue domain with a user simulator object), `simulated` (a
  dialogue domain with its simulator file), `quiz` (the Quiz with its users), `bound` (a domain bound to a
  gymnasium environment, such as Taxi). Each is a `base.PrimitiveEnv`.
- Hierarchy adapters, which offer a world's whole hierarchy to flat agents: `flat` (the pure stepping, with
  the joint action mask), `torchrl` (a TorchRL `EnvBase`) and `pettingzoo` (an AEC environment of two agents).

Worlds import no adapter; the adapters import torch or PettingZoo only in their own modules.
"""

from hmarl.envs.quiz import QuizEnv, RewardComponents
from hmarl.envs.simulated import SimulatedEnv

__all__ = ["QuizEnv", "RewardComponents", "SimulatedEnv"]
