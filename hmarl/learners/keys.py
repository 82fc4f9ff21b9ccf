"""The names of a batch's entries: TorchRL's keys, which the replay's storage, `SMDPQLoss` and saved buffers
use.

Apart from the loss so that a learner on the fused backend, which reads the same storage, imports neither
torchrl nor tensordict, the slowest imports of a process's start.
"""

OBSERVATION = "observation"
ACTION = "action"
STEPS = "steps_to_next_obs"
REWARD = ("next", "reward")
NEXT_OBSERVATION = ("next", "observation")
NEXT_MASK = ("next", "action_mask")
TERMINATED = ("next", "terminated")
WEIGHT = "weight"
MASK_NUMBER = ("next", "mask_number")
"""The next state's mask as its number in the replay's table of masks (what the fused update reads)."""
ACTION_VALUE = "action_value"
"""A network module's output: Q(s, a) of every joint action."""
