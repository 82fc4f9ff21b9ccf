"""The neural learner: masked joint choices, the TorchRL module path, stored-state checks, seeding, round
trips."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from tensordict import TensorDict
from torchrl.data import Categorical
from torchrl.modules import QValueActor

from hmarl.cli import main
from hmarl.domain.loader import parse_domain
from hmarl.domain.spec import AllowedActions, Domain
from hmarl.errors import ConfigError
from hmarl.executor import Executor
from hmarl.executor.contract import SubtaskTransition
from hmarl.learners import Learner, NeuralConfig, NeuralLearner, TabularConfig, make_learner
from hmarl.paths import CONFIGS
from hmarl.runs.config import load_experiment
from hmarl.runs.factory import make_env, make_executor

VERBAL, GESTURES = 6, 4


def grid_domain() -> Domain:
    """One subtask over X (4 values) and Y (3 values), with 6 verbal actions and 4 gestures (None last)."""
    verbal = [f"say{i}" for i in range(VERBAL)]
    gestures = [f"g{i}" for i in range(GESTURES - 1)] + ["None"]
    document = {
        "domain": "grid",
        "variables": {"X": ["x0", "x1", "x2", "x3"], "Y": ["y0", "y1", "y2"]},
        "nonverbal_actions": {g: g for g in gestures},
        "verbal_actions": {v: {} for v in verbal},
        "subtasks": {
            "root": {
                "id": [0, 0],
                "variables": ["X", "Y"],
                "verbal": verbal,
                "nonverbal": gestures,
                "terminal": {"X": "x3"},
                "constraints": [{"verbal": verbal, "nonverbal": gestures}],
            }
        },
        "reward": {"source": "environment"},
    }
    return parse_domain(document, file="<grid>")


GRID = grid_domain()
ROOT = GRID.subtasks[0]


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**16),
    head=st.sampled_from(["factored", "factored_lowrank", "joint"]),
    hidden=st.sampled_from([(), (8,), (8, 5)]),
    state=st.tuples(st.integers(0, 3), st.integers(0, 2)),
    mask=st.lists(st.booleans(), min_size=VERBAL * GESTURES, max_size=VERBAL * GESTURES).filter(any),
)
def test_choices_are_the_masked_joint_argmax_and_never_forbidden(
    seed: int, head: str, hidden: tuple[int, ...], state: tuple[int, int], mask: list[bool]
) -> None:
    learner = NeuralLearner(GRID, NeuralConfig(head=head, hidden=hidden), seed=seed)  # type: ignore[arg-type]
    pairs = tuple((a // GESTURES, a % GESTURES) for a, allowed in enumerate(mask) if allowed)
    allowed = AllowedActions.build(pairs, ROOT.joint_shape)
    # Brute force: every pair's value from the network's full joint grid, the best allowed one.
    grid = learner.values(ROOT, state)
    best = max(pairs, key=lambda pair: grid[pair])
    rng = np.random.default_rng(seed)
    assert learner.act(ROOT, state, allowed, rng, explore=False) == best
    exploring = NeuralLearner(GRID, NeuralConfig(head=head, hidden=hidden, epsilon=1.0), seed=seed)  # type: ignore[arg-type]
    chosen = {exploring.act(ROOT, state, allowed, rng, explore=True) for _ in range(200)}
    assert chosen <= set(pairs)
    assert len(chosen) == len(pairs) or len(pairs) > 30  # uniform over the allowed pairs


def test_the_choice_is_the_torchrl_q_value_actors() -> None:
    """The numpy choice equals TorchRL's `QValueActor` over the subtask's module with the joint action
    mask."""
    learner = NeuralLearner(GRID, NeuralConfig(head="factored_lowrank", hidden=(16,)), seed=5)
    actor = QValueActor(
        learner.module(ROOT),
        in_keys=["observation"],
        spec=Categorical(VERBAL * GESTURES),
        action_mask_key="action_mask",
    )
    rng = np.random.default_rng(0)
    for _ in range(100):
        state = (int(rng.integers(4)), int(rng.integers(3)))
        flat = rng.random(VERBAL * GESTURES) < 0.4
        flat[int(rng.integers(len(flat)))] = True
        pairs = tuple((int(a) // GESTURES, int(a) % GESTURES) for a in np.flatnonzero(flat))
        allowed = AllowedActions.build(pairs, ROOT.joint_shape)
        batch = TensorDict(
            {"observation": torch.tensor([state]), "action_mask": torch.from_numpy(flat[None])},
            batch_size=[1],
        )
        action = int(actor(batch)["action"][0])
        assert learner.act(ROOT, state, allowed, rng, explore=False) == (
            action // GESTURES,
            action % GESTURES,
        )


def test_a_non_terminal_state_with_nothing_allowed_is_refused_where_it_is_stored() -> None:
    learner = NeuralLearner(GRID, NeuralConfig())
    nothing = AllowedActions.build((), ROOT.joint_shape)
    transition = SubtaskTransition((0, 0), (1, 2), -1.0, 1, (2, 1), nothing, False)
    with pytest.raises(ValueError, match=r"M\(0,0\) root.*\{X: x2, Y: y1\}"):
        learner.learn(ROOT, transition)
    learner.learn(ROOT, transition._replace(terminal=True))  # a terminal state needs nothing allowed


TAXI = CONFIGS / "experiments" / "taxi_neural.yaml"
QUIZ = CONFIGS / "experiments" / "quiz_joint_neural.yaml"


def quick(path: Path, **neural: Any) -> Any:
    """An experiment with small neural settings, so that updates start within a few episodes."""
    config = load_experiment(path)
    settings = {"learning_starts": 64, "batch_size": 32, "update_every": 2, **neural}
    agent = config.agent.__class__(
        **{**config.agent.__dict__, "neural": NeuralConfig(**{**config.agent.neural.__dict__, **settings})}
    )
    return config.__class__(**{**config.__dict__, "agent": agent})


def trained(config: Any, seed: int, episodes: int) -> tuple[Learner, Executor, np.random.Generator]:
    env = make_env(config, seed=seed)
    learner = make_learner(env.domain, config, seed=seed)
    executor = make_executor(config, learner, env)
    rng = np.random.default_rng(seed)
    for episode in range(episodes):
        executor.run_episode(rng, seed=seed if episode == 0 else None)
    return learner, executor, rng


def tensors(state: Any) -> list[torch.Tensor]:
    """Every tensor of a (nested) state dict, in order."""
    if isinstance(state, torch.Tensor):
        return [state]
    if isinstance(state, dict):
        return [t for value in state.values() for t in tensors(value)]
    if isinstance(state, list | tuple):
        return [t for value in state for t in tensors(value)]
    return []


def same_state(a: Any, b: Any) -> bool:
    left, right = tensors(a), tensors(b)
    return len(left) == len(right) and all(
        x.dtype == y.dtype and torch.equal(x, y) for x, y in zip(left, right, strict=True)
    )


def test_same_seed_same_parameters_and_another_seed_others() -> None:
    config = quick(TAXI)
    first, _, _ = trained(config, 1, 15)
    second, _, _ = trained(config, 1, 15)
    other, _, _ = trained(config, 2, 15)
    assert sum(s["updates"] for s in first.state_dict()["subtasks"].values()) > 50
    assert same_state(first.state_dict(), second.state_dict())
    assert not same_state(first.state_dict(), other.state_dict())


@pytest.mark.parametrize("kind", ["tabular", "neural"])
def test_round_trip_keeps_values_choices_and_further_training(kind: str, tmp_path: Path) -> None:
    """Stable-Baselines3's check: train, save, load, compare values and greedy choices, train both on,
    compare."""
    config = (
        quick(QUIZ)
        if kind == "neural"
        else load_experiment(CONFIGS / "experiments" / "quiz_joint_tabular.yaml")
    )
    learner, executor, rng = trained(config, 4, 40)
    saved = io.BytesIO()
    torch.save(learner.state_dict(), saved)
    copy = make_learner(executor.domain, config, seed=99)  # another seed: everything must come from the file
    saved.seek(0)
    copy.load_state_dict(torch.load(saved, weights_only=True))
    env = make_env(config, seed=4)
    twin = make_executor(config, copy, env)
    states = [
        (subtask, state)
        for subtask in executor.domain.subtasks
        for state in list({t[0] for t in _visited(learner, subtask)})[:20]
    ]
    assert len(states) > 20
    greedy = np.random.default_rng(0), np.random.default_rng(0)
    for subtask, state in states:
        allowed = executor.allowed(subtask, _full(executor.domain, subtask, state))
        if not allowed:
            continue
        for action in allowed:
            assert copy.value(subtask, state, action) == learner.value(subtask, state, action)
        assert copy.act(subtask, state, allowed, greedy[0], explore=False) == learner.act(
            subtask, state, allowed, greedy[1], explore=False
        )
    # Both train on, from the same generator state and environment state: the same episodes, the same state.
    twin_rng = np.random.default_rng()
    twin_rng.bit_generator.state = rng.bit_generator.state
    env.reset(seed=4)
    executor.env.reset(seed=4)
    on = [executor.run_episode(rng) for _ in range(10)]
    on_copy = [twin.run_episode(twin_rng) for _ in range(10)]
    assert on == on_copy
    if kind == "neural":
        assert same_state(learner.state_dict(), copy.state_dict())
    else:
        assert learner.state_dict() == copy.state_dict()


def _visited(learner: Learner, subtask: Any) -> list[tuple[Any, ...]]:
    state = learner.state_dict()["subtasks"][subtask.name]
    if "q" in state:  # tabular rows: [state by name, verbal, non-verbal, q]
        names = [learner.domain.variables[v].values for v in subtask.variables]  # type: ignore[attr-defined]
        return [
            (tuple(values.index(x) for values, x in zip(names, row[0], strict=True)),) for row in state["q"]
        ]
    stored = state["replay"]
    if not stored["stored"]:
        return []
    return [(tuple(int(x) for x in row),) for row in stored["data"]["observation"]]


def _full(domain: Domain, subtask: Any, state: tuple[int, ...]) -> tuple[int, ...]:
    from hmarl.domain.analysis import full_state

    return full_state(domain, subtask.variables, state)


def test_loading_refuses_another_learner_or_broken_values() -> None:
    config = quick(TAXI)
    learner, executor, _ = trained(config, 0, 3)
    tabular = make_learner(executor.domain, TabularConfig())
    with pytest.raises(ValueError, match="not a neural one"):
        learner.load_state_dict(tabular.state_dict())
    with pytest.raises(ValueError, match="not a tabular one"):
        tabular.load_state_dict(learner.state_dict())
    broken = learner.state_dict()
    weight = next(iter(broken["subtasks"]["root"]["network"]))
    broken["subtasks"]["root"]["network"][weight] = broken["subtasks"]["root"]["network"][weight] * float(
        "nan"
    )
    with pytest.raises(ValueError, match="not finite"):
        make_learner(executor.domain, config).load_state_dict(broken)


@pytest.mark.parametrize(
    ("line", "key"),
    [
        ("    lr: 0.001", "agent.neural.lr"),
        ("    hidden: [64]", "agent.neural.hidden"),
        ("    head: factored", "agent.neural.head"),
    ],
)
def test_bad_neural_settings_name_the_key(
    line: str, key: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = TAXI.read_text().replace("../", str(TAXI.parent.parent) + "/")
    bad = {
        "agent.neural.lr": "    lr: -1",
        "agent.neural.hidden": "    hidden: [0]",
        "agent.neural.head": "    head: both",
    }
    path = tmp_path / "bad.yaml"
    path.write_text(text.replace(line, bad[key]))
    with pytest.raises(ConfigError) as caught:
        load_experiment(path)
    assert caught.value.key == key and caught.value.file == str(path)
    assert main(["train", str(path), "--out", str(tmp_path / "run")]) == 2
    error = capsys.readouterr().err
    assert key in error and str(path) in error and len(error.strip().splitlines()) == 1


def test_an_unknown_neural_setting_is_named(tmp_path: Path) -> None:
    text = TAXI.read_text().replace("../", str(TAXI.parent.parent) + "/")
    path = tmp_path / "bad.yaml"
    path.write_text(text.replace("    lr: 0.001", "    lr: 0.001\n    learning_rate: 0.1"))
    with pytest.raises(ConfigError, match="unknown key") as caught:
        load_experiment(path)
    assert caught.value.key == "agent.neural.learning_rate"


def test_a_neural_run_directory_holds_the_weights_and_evaluates(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert main(["train", str(TAXI), "--episodes", "4", "--seed", "2", "--out", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"config.yaml", "run.json", "episodes.csv", "checkpoints", "weights.pt"} <= names
    assert any(name.startswith("events.out.tfevents.") for name in names)
    assert main(["evaluate", str(out), "--episodes", "3", "--json"]) == 0
