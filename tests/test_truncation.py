"""What each subtask learns when the step cap cuts an episode, computed by hand.

At a truncation the world has not ended, so no subtask may learn a termination it did not reach, and none may
take a max over actions it was not going to choose: a subtask that ended on the last step learns a
termination; the deepest subtask still running bootstraps on the max over what it may do next; each subtask
above it, whose child is still running, bootstraps on that child, R + gamma**tau * Q(s', child).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from hmarl.domain.loader import parse_domain
from hmarl.domain.spec import Domain
from hmarl.executor import Executor
from hmarl.learners.tabular import TabularConfig, TabularLearner
from tests.test_hsmq_convergence import max_error
from tests.test_hsmq_update import TOY, EffectsEnv, q

ONE_LEVEL: dict[str, Any] = {
    "domain": "go",
    "variables": {"Place": ["a", "b", "end"]},
    "nonverbal_actions": {"None": "no gesture"},
    "verbal_actions": {"Go": {"effects": {"Place": "b"}}, "Stop": {"effects": {"Place": "end"}}},
    "subtasks": {
        "root": {
            "id": [0, 0],
            "variables": ["Place"],
            "verbal": ["Stop"],
            "nonverbal": ["None"],
            "children": ["leaf"],
            "terminal": {"Place": "end"},
            "constraints": [
                {"when": {"Place": "a"}, "children": ["leaf"]},
                {"when": {"Place": "b"}, "verbal": ["Stop"]},
            ],
        },
        "leaf": {
            "id": [1, 0],
            "variables": ["Place"],
            "verbal": ["Go"],
            "nonverbal": ["None"],
            "terminal": {"Place": "b"},
            # The rule still allows Go in b, where the leaf has ended: a bootstrap there would find a value.
            "constraints": [{"verbal": ["Go"]}],
        },
    },
    "reward": {"source": "environment"},
}


def constant(initial: float) -> TabularConfig:
    return TabularConfig(gamma=0.9, epsilon=0.0, initial_q=initial, alpha_schedule="constant", alpha=1.0)


@pytest.mark.parametrize("max_steps", [1, 2])
def test_a_subtask_that_ends_on_the_last_step_learns_a_termination(max_steps: int) -> None:
    """Go costs 1 and ends the leaf, so Q(a, Go) = -1 whether or not the episode is cut right there
    (bootstrapping from the ended leaf's b would give -1 + 0.9 * 5 = 3.5). The root, which stays, bootstraps
    on Stop at b: 3.5."""
    domain = parse_domain(ONE_LEVEL, file="<go>")
    learner = TabularLearner(domain, constant(5.0))
    stats = Executor(EffectsEnv(domain, {"Go": -1.0, "Stop": 0.0}), learner, max_steps=max_steps).run_episode(
        np.random.default_rng(0)
    )
    assert stats.truncated == (max_steps == 1)
    assert q(learner, domain, "leaf", {"Place": "a"}, "Go") == pytest.approx(-1.0, abs=1e-12)
    assert q(learner, domain, "root", {"Place": "a"}, "leaf") == pytest.approx(-1.0 + 0.9 * 5.0, abs=1e-12)


def test_ancestors_of_a_running_child_bootstrap_on_that_child() -> None:
    """The toy's root -> mid -> leaf, cut after the leaf's first step (a -> b, cost 1). With Q(b, ring) = 1
    (the initial value), Q_mid(b, leaf) = 3 and Q_root((b, off), mid) = 2 set beforehand:

        leaf (a, step):  -1 + .9 * max_b Q_leaf  = -1 + .9 * 1 = -0.1   (deepest running: the max)
        mid (a, leaf):   -1 + .9 * Q_mid(b, leaf) = -1 + .9 * 3 = 1.7   (its leaf is still running)
        root (a, mid):   -1 + .9 * Q_root(b, mid) = -1 + .9 * 2 = 0.8   (its mid is still running)

    neither a termination (-1) nor a max over what mid or root may do in b (nothing is allowed there).
    """
    toy: Domain = parse_domain(TOY, file="<toy>")
    learner = TabularLearner(toy, constant(1.0))
    mid, root = toy.subtask("mid"), toy.subtask("root")
    b = toy.variables[toy.variable("Phase")].values.index("b")
    learner.tables[mid.index][(b,)] = {(mid.child_slot(toy.subtask("leaf").index), 0): 3.0}
    learner.tables[root.index][(b, 0)] = {(root.child_slot(mid.index), 0): 2.0}
    stats = Executor(EffectsEnv(toy), learner, max_steps=1).run_episode(np.random.default_rng(0))
    assert stats.truncated and stats.steps == 1
    assert q(learner, toy, "leaf", {"Phase": "a"}, "step") == pytest.approx(-0.1, abs=1e-12)
    assert q(learner, toy, "mid", {"Phase": "a"}, "leaf") == pytest.approx(1.7, abs=1e-12)
    assert q(learner, toy, "root", {"Phase": "a", "Alarm": "off"}, "mid") == pytest.approx(0.8, abs=1e-12)


def test_a_termination_never_bootstraps() -> None:
    """Run the toy to its end: the root's last update is the reward alone, 5; the leaf's ring, left by the
    alarm's transition, is its cost alone, -2."""
    toy = parse_domain(TOY, file="<toy>")
    learner = TabularLearner(toy, constant(1.0))
    Executor(EffectsEnv(toy), learner, max_steps=10).run_episode(np.random.default_rng(0))
    assert q(learner, toy, "root", {"Phase": "b", "Alarm": "on"}, "finish") == pytest.approx(5.0)
    assert q(learner, toy, "leaf", {"Phase": "b"}, "ring") == pytest.approx(-2.0)


@pytest.mark.slow
@pytest.mark.parametrize(("levels", "seed"), [(2, 0), (2, 2), (3, 0), (3, 5)])
def test_hsmq_converges_with_truncated_episodes(levels: int, seed: int) -> None:
    """HSMQ against the DP optimum when a cap of 3 primitive steps cuts 20-73 % of the episodes.

    Measured (600,000 steps; children end wherever their parents do, see `random_smdp(nested=...)`): largest
    errors 0.0038, 0.0011, 0.0059, 0.0082 with the rules above; 0.094, 0.102, 0.102, 0.388 when every subtask
    bootstrapped on its own max at a truncation. Without nested terminals a child can run on through a state
    where its parent has ended, where the parent never chooses and so never learns the Q(s', child) that it
    would bootstrap on (one such case, 3 levels and seed 2, stays at 0.07 whatever the budget).
    """
    error, truncated = max_error(levels, seed, steps=600_000, max_steps=3, nested=True)
    assert truncated >= 0.2
    assert error <= 0.02
