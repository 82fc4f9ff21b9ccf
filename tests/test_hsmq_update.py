"""HSMQ's update, computed by hand on a three-level toy hierarchy.

root -> mid -> leaf. The leaf takes `step` (cost 1) and then `ring` (cost 2), which sets Alarm on; the model
transition `alarm` (from mid) then unwinds two levels to the root, which takes `finish` (reward 5) and ends.
Each state allows exactly one joint action, so the run is the same every time, and with gamma = 0.9,
alpha = 0.5 (constant) and initial Q = 0 the updates are:

    episode 1                                         episode 2
    leaf (a, step):  0 + .5(-1 + .9 * 0 - 0)   = -0.5     -0.5 + .5(-1 + .9(-1) + .5)     = -1.2
    leaf (b, ring):  0 + .5(-2 - 0)            = -1.0     -1.0 + .5(-2 + 1)               = -1.5
    mid (a, leaf):   0 + .5(-1 + .9(-2) - 0)   = -1.4     -1.4 + .5(-2.8 + 1.4)           = -2.1
    root (a, mid):   0 + .5(-2.8 + .81 * 0)    = -1.4     -1.4 + .5(-2.8 + .81 * 2.5 + 1.4) = -1.0875
    root (b, finish): 0 + .5(5 - 0)            = 2.5      2.5 + .5(5 - 2.5)               = 3.75

The leaf's and mid's updates at the transition are terminations (they were left); the root's update of its
two-step action `mid` bootstraps, with gamma**2, on what it may do next (`finish`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from hmarl.domain.loader import parse_domain
from hmarl.domain.spec import Domain
from hmarl.executor import Executor
from hmarl.learners.tabular import TabularConfig, TabularLearner

TOY = {
    "domain": "toy",
    "variables": {"Phase": ["a", "b", "done"], "Alarm": ["off", "on"]},
    "nonverbal_actions": {"None": "no gesture"},
    "verbal_actions": {
        "step": {"effects": {"Phase": "b"}},
        "ring": {"effects": {"Alarm": "on"}},
        "finish": {"effects": {"Phase": "done"}},
    },
    "subtasks": {
        "root": {
            "id": [0, 0],
            "variables": ["Phase", "Alarm"],
            "verbal": ["finish"],
            "nonverbal": ["None"],
            "children": ["mid"],
            "terminal": {"Phase": "done"},
            "constraints": [
                {"when": {"Phase": "a", "Alarm": "off"}, "children": ["mid"]},
                {"when": {"Alarm": "on"}, "verbal": ["finish"]},
            ],
        },
        "mid": {
            "id": [1, 0],
            "variables": ["Phase"],
            "verbal": [],
            "nonverbal": ["None"],
            "children": ["leaf"],
            "terminal": {"Phase": "done"},
            "constraints": [{"when": {"Phase": "a"}, "children": ["leaf"]}],
        },
        "leaf": {
            "id": [2, 0],
            "variables": ["Phase"],
            "verbal": ["step", "ring"],
            "nonverbal": ["None"],
            "terminal": {"Phase": "done"},
            "constraints": [
                {"when": {"Phase": "a"}, "verbal": ["step"]},
                {"when": {"Phase": "b"}, "verbal": ["ring"]},
            ],
        },
    },
    "transitions": [{"name": "alarm", "from": ["mid"], "when": {"Alarm": "on"}, "to": "root"}],
    "reward": {"source": "environment"},
}
COSTS = {"step": -1.0, "ring": -2.0, "finish": 5.0}


class EffectsEnv:
    """Applies the domain's effects deterministically, with a fixed reward per verbal action."""

    def __init__(self, domain: Domain, costs: dict[str, float] | None = None) -> None:
        self.domain = domain
        self.costs = COSTS if costs is None else costs
        self.state = domain.initial_state()

    def reset(self, *, seed: int | None = None, options: Any = None) -> tuple[Any, dict[str, Any]]:
        self.state = self.domain.initial_state()
        return self.state, {}

    def reset_to(self, state: tuple[int, ...]) -> Any:
        self.state = tuple(state)
        return self.state

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        verbal = self.domain.verbal[int(action[0])]
        self.state = verbal.effect.apply(self.state)
        done = self.domain.subtasks[self.domain.root].terminal.holds(self.state)
        return self.state, self.costs.get(verbal.name, -1.0), done, False, {}


def q(learner: TabularLearner, domain: Domain, subtask: str, state: dict[str, str], choice: str) -> float:
    task = domain.subtask(subtask)
    full = list(domain.initial_state())
    for name, value in state.items():
        index = domain.variable(name)
        full[index] = domain.variables[index].values.index(value)
    slot = (
        task.child_slot(domain.subtask(choice).index)
        if choice in task_names(domain)
        else task.verbal.index(domain.verbal_index(choice))
    )
    return learner.value(task, task.project(tuple(full)), (slot, 0))


def task_names(domain: Domain) -> set[str]:
    return {s.name for s in domain.subtasks}


@pytest.fixture
def toy() -> Domain:
    return parse_domain(TOY, file="<toy>")


def test_hand_computed_updates_over_two_episodes(toy: Domain) -> None:
    learner = TabularLearner(
        toy, TabularConfig(gamma=0.9, epsilon=0.0, initial_q=0.0, alpha_schedule="constant", alpha=0.5)
    )
    executor = Executor(EffectsEnv(toy), learner, max_steps=10)
    rng = np.random.default_rng(0)
    expected = [
        {
            "leaf a step": -0.5,
            "leaf b ring": -1.0,
            "mid a leaf": -1.4,
            "root a mid": -1.4,
            "root b finish": 2.5,
        },
        {
            "leaf a step": -1.2,
            "leaf b ring": -1.5,
            "mid a leaf": -2.1,
            "root a mid": -1.0875,
            "root b finish": 3.75,
        },
    ]
    for values in expected:
        stats = executor.run_episode(rng)
        assert (stats.reward, stats.steps, stats.terminated) == (2.0, 3, True)
        measured = {
            "leaf a step": q(learner, toy, "leaf", {"Phase": "a"}, "step"),
            "leaf b ring": q(learner, toy, "leaf", {"Phase": "b"}, "ring"),
            "mid a leaf": q(learner, toy, "mid", {"Phase": "a"}, "leaf"),
            "root a mid": q(learner, toy, "root", {"Phase": "a", "Alarm": "off"}, "mid"),
            "root b finish": q(learner, toy, "root", {"Phase": "b", "Alarm": "on"}, "finish"),
        }
        assert measured == pytest.approx(values, abs=1e-12)


def test_alpha_schedules_count_what_the_docs_say(toy: Domain) -> None:
    updates = TabularLearner(toy, TabularConfig(alpha_schedule="subtask_updates"))
    visits = TabularLearner(toy, TabularConfig(alpha_schedule="visits"))
    for learner in (updates, visits):
        Executor(EffectsEnv(toy), learner, max_steps=10).run_episode(np.random.default_rng(0))
    leaf = toy.subtask("leaf")
    a, b = leaf.project(toy.initial_state()), (1,)
    # The leaf made two updates, one per (s, a): the next update's tau is 2 per subtask, 1 per visit.
    assert updates.alpha(leaf, a, (0, 0)) == pytest.approx(100 / 102)
    assert visits.alpha(leaf, a, (0, 0)) == pytest.approx(100 / 101)
    assert visits.alpha(leaf, b, (1, 0)) == pytest.approx(100 / 101)
