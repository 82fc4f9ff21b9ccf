"""hmarl: hierarchical multiagent reinforcement learning for coordinating verbal and non-verbal robot actions.

Implements Cuayáhuitl & Dethlefs, *Hierarchical Multiagent Reinforcement Learning for Coordinating Verbal and
Non-verbal Actions in Robots*: a hierarchy of subtasks M(i,j), each with a verbal and a non-verbal learner whose
joint action is executed in parallel.
"""

__version__ = "0.1.0"
