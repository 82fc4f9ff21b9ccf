"""The executor never picks a joint action that the constraints forbid, on random small domains."""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hmarl.domain.baselines import verbal_only
from hmarl.domain.conditions import State
from hmarl.domain.loader import parse_domain
from hmarl.domain.spec import AllowedActions, Domain, JointAction, Subtask
from hmarl.executor import Executor
from hmarl.learners.tabular import TabularConfig, TabularLearner
from tests.test_hsmq_update import EffectsEnv

VALUES = ["v0", "v1", "v2", "v3"]
VERBAL = ["p0", "p1", "p2", "p3"]
GESTURES = ["g0", "g1", "None"]


@st.composite
def domains(draw: st.DrawFn) -> dict[str, Any]:
    verbal = {
        name: {"effects": {draw(st.sampled_from(["X", "Y"])): draw(st.sampled_from(VALUES[:2]))}}
        for name in VERBAL
    }
    verbal["p3"] = {"effects": {"X": "v3"}}  # the root can always end
    subtasks: dict[str, Any] = {}
    children = {"root": ["c1", "c2"], "c1": [], "c2": []}
    for level, name in enumerate(["root", "c1", "c2"]):
        ends = (
            ["v3"]
            if name == "root"
            else sorted(set(draw(st.lists(st.sampled_from(VALUES), min_size=1, max_size=2))) | {"v3"})
        )
        rules: list[dict[str, Any]] = [{"verbal": [draw(st.sampled_from(VERBAL))], "nonverbal": ["None"]}]
        for _ in range(draw(st.integers(1, 3))):
            rules.append(
                {
                    "when": {
                        "X": sorted(set(draw(st.lists(st.sampled_from(VALUES), min_size=1, max_size=3))))
                    },
                    "verbal": sorted(set(draw(st.lists(st.sampled_from(VERBAL), min_size=1, max_size=3)))),
                    "nonverbal": sorted(
                        set(draw(st.lists(st.sampled_from(GESTURES), min_size=1, max_size=3)))
                    ),
                }
            )
        for child in children[name]:
            rules.append({"when": {"Y": draw(st.sampled_from(["v0", "v1"]))}, "children": [child]})
        subtasks[name] = {
            "id": [min(level, 1), max(level - 1, 0)],
            "variables": ["X", "Y"],
            "verbal": VERBAL,
            "nonverbal": GESTURES,
            "children": children[name],
            "terminal": {"X": ends},
            "constraints": rules,
        }
    return {
        "domain": "random",
        "variables": {"X": VALUES, "Y": ["v0", "v1"]},
        "nonverbal_actions": {g: g for g in GESTURES},
        "verbal_actions": verbal,
        "subtasks": subtasks,
        "reward": {"source": "environment"},
    }


def allowed_by_rules(domain: Domain, subtask: Subtask, state: State) -> set[JointAction]:
    """The constraints' allowed set, recomputed from the rules without `Subtask.allowed`."""
    pairs: set[JointAction] = set()
    for rule in subtask.rules:
        if all(state[i] in values for i, values in rule.when.all_tests()):
            pairs |= {(v, n) for v in rule.verbal for n in rule.nonverbal}
            pairs |= {(len(subtask.verbal) + c, subtask.none_slot) for c in rule.children}
    return pairs


class Watched(TabularLearner):
    """A tabular learner that records every choice with the full state it was made in."""

    def __init__(self, domain: Domain, env: EffectsEnv) -> None:
        super().__init__(domain, TabularConfig(epsilon=0.5))
        self.env = env
        self.choices: list[tuple[Subtask, State, JointAction]] = []

    def act(
        self,
        subtask: Subtask,
        state: State,
        allowed: AllowedActions,
        rng: np.random.Generator,
        *,
        explore: bool,
    ) -> JointAction:
        choice = super().act(subtask, state, allowed, rng, explore=explore)
        self.choices.append((subtask, self.env.state, choice))
        return choice


@settings(max_examples=60, deadline=None)
@given(document=domains(), seed=st.integers(0, 2**16), fixed=st.booleans())
def test_executor_never_picks_a_forbidden_joint_action(
    document: dict[str, Any], seed: int, fixed: bool
) -> None:
    domain = parse_domain(document, file="<random>")
    env = EffectsEnv(domain)
    learner = Watched(domain, env)
    restriction = verbal_only(domain) if fixed else None
    executor = Executor(env, learner, max_steps=25, restriction=restriction)
    rng = np.random.default_rng(seed)
    for _ in range(3):
        executor.run_episode(rng)
    assert learner.choices
    for subtask, state, (verbal_slot, nonverbal_slot) in learner.choices:
        allowed = allowed_by_rules(domain, subtask, state)
        assert (verbal_slot, nonverbal_slot) in allowed
        if subtask.slot_child(verbal_slot) is not None:
            assert nonverbal_slot == subtask.none_slot
        elif fixed and (verbal_slot, subtask.none_slot) in allowed:
            # Verbal-only: no gesture wherever the constraints allow none with that verbal action.
            assert nonverbal_slot == subtask.none_slot
