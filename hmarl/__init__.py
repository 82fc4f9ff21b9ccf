"""hmarl: hierarchical multiagent reinforcement learning for coordinating verbal and non-verbal robot actions.

Implements Cuayáhuitl & Dethlefs, *Hierarchical Multiagent Reinforcement Learning for Coordinating Verbal and
Non-verbal Actions in Robots*: a hierarchy of subtasks M(i,j), each with a verbal and a non-verbal learner
whose joint action is executed in parallel.

The Python API (docs/api.md): `hmarl.load(RUN)` gives a trained run's `Policy`, which `decide`s what the robot
says and which gesture it makes in a state given by the domain's variables by name (a `Decision`). They are
loaded when first used (`hmarl.api`), so that `import hmarl` imports nothing else.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from hmarl.version import __version__

if TYPE_CHECKING:
    from hmarl.api import Decision, Policy, load

__all__ = ["Decision", "Policy", "__version__", "load"]


def __getattr__(name: str) -> Any:
    if name in ("Decision", "Policy", "load"):
        from hmarl import api

        return getattr(api, name)
    raise AttributeError(f"module 'hmarl' has no attribute {name!r}")
