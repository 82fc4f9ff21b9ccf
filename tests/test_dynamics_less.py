"""A domain whose dynamics are not in its file (an environment of its own drives it): the reachability search
says it cannot explore it, and the neural learner's `state_index` code indexes each subtask's product space.

The hierarchies are random, written as YAML text the way a user would write them: one 5-valued variable, a
root with two children, joint actions (three verbal actions, three gestures), no user acts.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from hmarl.domain.analysis import PRODUCT_LIMIT, analyse, indexed_states
from hmarl.domain.loader import load_domain, parse_domain
from hmarl.domain.spec import Domain
from hmarl.errors import DomainError
from hmarl.executor import Executor
from hmarl.learners import NeuralLearner, TabularConfig
from tests.smdp import RandomSMDP, TableEnv
from tests.test_neural_parity import EXACT, mirror

VALUES = 5


def hierarchy_text(rng: np.random.Generator, *, values: int = VALUES, variables: int = 1) -> str:
    """A random three-subtask hierarchy as YAML: each subtask ends in one random value of S."""
    ends = {name: f"s{int(rng.integers(values))}" for name in ("root", "left", "right")}
    names = ", ".join(f"s{i}" for i in range(values))
    extra = "".join(f"\n  X{i}: [{names}]" for i in range(1, variables))
    seen = ", ".join(["S", *(f"X{i}" for i in range(1, variables))])
    text = f"""
domain: dynamics_in_code
variables:
  S: [{names}]{extra}
verbal_actions: {{a0: {{}}, a1: {{}}, a2: {{}}}}
nonverbal_actions: {{None: no gesture, Nod: a nod, Wave: a wave}}
reward: {{source: environment}}
subtasks:
  root:
    id: [0, 0]
    variables: [{seen}]
    verbal: [a0]
    nonverbal: [None, Nod]
    children: [left, right]
    terminal: {{S: {ends["root"]}}}
    constraints:
      - {{verbal: [a0], nonverbal: [None, Nod]}}
      - {{when: {{S: {{not: {ends["left"]}}}}}, children: [left]}}
      - {{when: {{S: {{not: {ends["right"]}}}}}, children: [right]}}
  left:
    id: [1, 0]
    variables: [S]
    verbal: [a0, a1]
    nonverbal: [None, Nod, Wave]
    terminal: {{S: {ends["left"]}}}
    constraints:
      - {{verbal: [a0, a1], nonverbal: [None, Nod, Wave]}}
  right:
    id: [1, 1]
    variables: [S]
    verbal: [a1, a2]
    nonverbal: [None, Wave]
    terminal: {{S: {ends["right"]}}}
    constraints:
      - {{verbal: [a1, a2], nonverbal: [None, Wave]}}
"""
    return text


def driven(domain: Domain, seed: int) -> TableEnv:
    """The domain's dynamics in code: each verbal action moves S at random, paying a random cost (the DP
    tests' environment)."""
    rng = np.random.default_rng(seed)
    ends = {
        s.name: {v for (v,) in indexed_states(domain)[s.name] if s.terminal.holds((v,))}
        for s in domain.subtasks
    }
    smdp = RandomSMDP(
        domain, rng.dirichlet(np.ones(VALUES), size=(3, VALUES)), -rng.random((3, VALUES)), ends, 0.8
    )
    return TableEnv(smdp, seed)


def domain_from(text: str) -> Domain:
    return parse_domain(yaml.safe_load(text), file="<hierarchy>")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_search_says_it_cannot_explore_such_a_domain(seed: int, tmp_path: Path) -> None:
    text = hierarchy_text(np.random.default_rng(seed))
    with pytest.raises(DomainError, match="cannot explore this domain"):
        analyse(domain_from(text))
    file = tmp_path / "hierarchy.yaml"
    file.write_text(text, encoding="utf-8")
    assert load_domain(file).name == "dynamics_in_code", "nothing in the file to check it against"


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_table_equivalent_indexes_the_product_space_and_follows_the_table(seed: int) -> None:
    domain = domain_from(hierarchy_text(np.random.default_rng(seed)))
    assert indexed_states(domain) == {s.name: tuple((v,) for v in range(VALUES)) for s in domain.subtasks}
    config = TabularConfig(gamma=0.8, epsilon=0.3, initial_q=0.0, alpha_schedule="visits")
    tabular, comparison = mirror(domain, config)
    executor = Executor(driven(domain, seed), tabular, max_steps=15)
    rng = np.random.default_rng(seed)
    while comparison.updates < 2000:
        executor.run_episode(rng)
    assert comparison.worst <= EXACT


def test_a_product_space_too_large_to_index_asks_for_the_states() -> None:
    values = 40  # 40**4 = 2.56e6 projected states for the root, over the limit
    assert values**4 > PRODUCT_LIMIT
    domain = domain_from(hierarchy_text(np.random.default_rng(0), values=values, variables=4))
    with pytest.raises(DomainError) as raised:
        NeuralLearner.table_equivalent(domain)
    message = str(raised.value)
    assert "states=" in message and "2560000 projected states" in message and "\n" not in message
    assert message.startswith("<hierarchy>: subtasks.root.variables: ")
    small = {s.name: [(0,) * len(s.variables)] for s in domain.subtasks}
    assert NeuralLearner.table_equivalent(domain, states=small).kind == "neural"
