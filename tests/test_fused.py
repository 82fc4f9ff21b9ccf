"""The fused update (`hmarl.learners.fused`) against the autograd reference, update for update: in float64
every parameter, target and Adam moment within 1e-10 after 1,000 updates, for every head, loss, encoding,
target and optimiser it covers; in float32 within float32's rounding. Some seeds are due and some not, as in
training."""

from __future__ import annotations

import copy
import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from hmarl.cli import main
from hmarl.learners import NeuralConfig
from hmarl.learners.networks import NetworkShape, OneHotLinear, SubtaskQNetwork
from hmarl.learners.replay import Pending
from hmarl.learners.stacked import SubtaskStack, learning_rate
from hmarl.runs.directory import read_run_info

UPDATES = 1_000
SEEDS = 2


def _stack(shape: NetworkShape, config: NeuralConfig) -> SubtaskStack:
    networks = []
    for seed in range(SEEDS):
        network = SubtaskQNetwork(shape)
        network.initialise(torch.Generator().manual_seed(seed))
        networks.append(network)
    targets = None if config.target == "none" else [copy.deepcopy(n).requires_grad_(False) for n in networks]
    stack = SubtaskStack(networks, targets, config, seeds=[11, 12])
    replay = stack.replay
    actions = shape.verbal * shape.nonverbal
    for seed in range(SEEDS):
        draw = np.random.default_rng(5 + seed)
        for _ in range(200):
            mask = np.zeros(actions, dtype=bool)
            mask[draw.choice(actions, size=min(3, actions), replace=False)] = True
            if draw.random() < 0.1:  # every action allowed: the table's number 0
                mask[:] = True
            observation = tuple(int(draw.integers(n)) for n in shape.sizes)
            following = tuple(int(draw.integers(n)) for n in shape.sizes)
            replay.pending[seed].append(
                Pending(
                    observation,
                    int(draw.integers(actions)),
                    float(draw.normal(scale=3.0)),
                    int(draw.integers(1, 4)),
                    following,
                    replay._intern(mask),
                    bool(draw.random() < 0.2),
                )
            )
    return stack


def _run(shape: NetworkShape, config: NeuralConfig) -> SubtaskStack:
    stack = _stack(shape, config)
    updates = [0] * SEEDS
    for number in range(UPDATES):
        due = [True, number % 3 != 1]  # the second seed sometimes not due: a partial stack
        rates = [learning_rate(config, updates[seed]) for seed in range(SEEDS)]
        stack.update(due, rates)
        for seed in range(SEEDS):
            updates[seed] += due[seed]
        if config.target == "hard" and number % 50 == 49:
            for seed in range(SEEDS):
                stack.copy_target(seed)
    return stack


def _shape(config: NeuralConfig, sizes: tuple[int, ...], hidden: tuple[int, ...]) -> NetworkShape:
    return NetworkShape(
        sizes=sizes,
        hidden=hidden,
        verbal=4,
        nonverbal=3,
        head=config.head,
        rank=config.rank,
        bias=config.bias,
        dtype=torch.float64 if config.dtype == "float64" else torch.float32,
    )


CASES = [
    ("factored", "l2", (3, 4, 2), (16,), "soft", "adam", "constant"),
    ("factored", "smooth_l1", (3, 4, 2), (16,), "soft", "adam", "constant"),
    ("factored_lowrank", "l2", (3, 4, 2), (16, 8), "soft", "adam", "constant"),
    ("factored_lowrank", "smooth_l1", (3, 4, 2), (), "hard", "adam", "subtask_updates"),
    ("joint", "l2", (3, 4, 2), (16,), "none", "adam", "constant"),
    ("joint", "smooth_l1", (3, 4, 2), (8, 8), "soft", "sgd", "subtask_updates"),
    ("factored", "l2", (OneHotLinear.dense_limit + 40,), (16,), "soft", "adam", "constant"),
    ("joint", "l2", (OneHotLinear.dense_limit + 40,), (), "hard", "sgd", "constant"),
]
"""Head, loss, code sizes (one past the dense limit: a gathered code), hidden layers, target, optimiser,
schedule."""


@pytest.mark.parametrize(("head", "loss", "sizes", "hidden", "target", "optimizer", "schedule"), CASES)
def test_the_fused_update_is_the_autograd_update_in_float64(
    head: str,
    loss: str,
    sizes: tuple[int, ...],
    hidden: tuple[int, ...],
    target: str,
    optimizer: str,
    schedule: str,
) -> None:
    config = NeuralConfig(
        dtype="float64",
        head=head,  # type: ignore[arg-type]
        loss=loss,  # type: ignore[arg-type]
        hidden=hidden,
        target=target,  # type: ignore[arg-type]
        optimizer=optimizer,  # type: ignore[arg-type]
        lr_schedule=schedule,  # type: ignore[arg-type]
        lr=0.01 if optimizer == "adam" else 0.05,
        batch_size=16,
        buffer_size=400,
        grad_clip=1.0,
        target_rate=0.05,
    )
    shape = _shape(config, sizes, hidden)
    fused = _run(shape, config)
    reference = _run(shape, dataclasses.replace(config, backend="autograd"))
    assert fused.backend.name == "fused" and reference.backend.name == "autograd"
    for name in ("flat", "target", "exp_avg", "exp_avg_sq"):
        mine, theirs = getattr(fused, name), getattr(reference, name)
        if theirs is None or theirs.numel() == 0:  # no target network; SGD keeps no moments
            assert mine is None or mine.numel() == 0
            continue
        assert float((mine.detach() - theirs.detach()).abs().max()) < 1e-10, name
        assert float(theirs.detach().abs().max()) > 0.0
    assert fused.steps == reference.steps
    assert float((fused.flat.detach() - _stack(shape, config).flat.detach()).abs().max()) > 1e-3  # it learnt


def test_the_fused_update_in_float32_is_within_its_rounding() -> None:
    config = NeuralConfig(batch_size=16, buffer_size=400, lr=0.01, grad_clip=1.0)
    shape = _shape(config, (3, 4, 2), (16,))
    fused = _run(shape, config)
    reference = _run(shape, dataclasses.replace(config, backend="autograd"))
    scale = float(reference.flat.detach().abs().max())
    difference = float((fused.flat.detach() - reference.flat.detach()).abs().max())
    assert difference < 1e-4 * scale, (difference, scale)


def test_sparse_sgd_stays_on_the_reference() -> None:
    config = NeuralConfig(
        encoding="state_index", optimizer="sgd", grad_clip=None, replay=False, hidden=(), head="joint"
    )
    shape = dataclasses.replace(_shape(config, (500,), ()), sparse=True)
    stack = _stack(shape, config)
    assert stack.backend.name == "autograd"


def test_a_run_saved_before_the_backend_setting_goes_on_on_the_reference(tmp_path: Path) -> None:
    """A neural run whose saved configuration has no `backend` (every setting is written out, so it was saved
    before the setting existed) was trained on autograd: it resumes and is evaluated on it, exactly."""
    out = tmp_path / "run"
    sets = ["--set", "agent.neural.learning_starts=16", "--set", "agent.neural.batch_size=8"]
    assert main(["train", "quiz_joint_neural", "--episodes", "3", *sets, "--out", str(out)]) == 0
    assert read_run_info(out)[0].agent.neural.backend == "fused"
    info = json.loads((out / "run.json").read_text())
    del info["config"]["agent"]["neural"]["backend"]
    (out / "run.json").write_text(json.dumps(info))
    assert read_run_info(out)[0].agent.neural.backend == "autograd"
    assert yaml.safe_load((out / "config.yaml").read_text())["agent"]["neural"]["backend"] == "fused"


@pytest.mark.parametrize(("backend", "loads"), [("fused", False), ("autograd", True)])
def test_only_the_reference_backend_imports_torchrl_and_tensordict(backend: str, loads: bool) -> None:
    """The fused update reads the replay as numpy: a run on it spares the ~2 s of importing torchrl and
    tensordict (torch._dynamo with them), which the reference's TorchRL loss needs."""
    script = f"""
import sys
from hmarl.paths import CONFIGS
from hmarl.runs.config import load_experiment
from hmarl.runs.factory import make_env, make_executor
from hmarl.learners import make_learner
import numpy as np
config = load_experiment(
    CONFIGS / "experiments" / "quiz_joint_neural.yaml",
    overrides=[("agent.neural.backend", "{backend}", "test"), ("agent.neural.learning_starts", 64, "test")],
)
env = make_env(config, seed=0)
learner = make_learner(env.domain, config, seed=0)
executor = make_executor(config, learner, env)
rng = np.random.default_rng(0)
updates = sum(len(executor.run_episode(rng).measured) for _ in range(30))
assert updates > 0, "no update was made"
print(sorted(name for name in ("torchrl", "tensordict") if name in sys.modules))
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == ("['tensordict', 'torchrl']" if loads else "[]"), done.stderr


def test_without_replay_the_fused_update_learns_each_transition_as_the_reference_does() -> None:
    """A learner without replay (plain SGD on each transition as it comes, a batch of one; the `visits`
    schedule's setting) on a dense code runs on the fused backend too: 1,000 transitions, float64."""
    config = NeuralConfig(
        dtype="float64", optimizer="sgd", replay=False, target="none", lr=0.05, hidden=(16,), grad_clip=None
    )
    shape = _shape(config, (3, 4, 2), (16,))
    stacks = []
    for backend in ("fused", "autograd"):
        stack = _stack(shape, dataclasses.replace(config, backend=backend))
        draw = np.random.default_rng(9)
        actions = shape.verbal * shape.nonverbal
        for number in range(UPDATES):
            mask = draw.random(actions) < 0.5
            mask[0] = True
            observation = tuple(int(draw.integers(n)) for n in shape.sizes)
            following = tuple(int(draw.integers(n)) for n in shape.sizes)
            stack.replay.pending[0].append(
                Pending(
                    observation,
                    int(draw.integers(actions)),
                    float(draw.normal()),
                    int(draw.integers(1, 4)),
                    following,
                    stack.replay._intern(mask),
                    bool(draw.random() < 0.2),
                )
            )
            stack.update([True, False], [config.lr / (1 + number / 100), config.lr])
        stacks.append(stack)
    fused, reference = stacks
    assert fused.backend.name == "fused" and reference.backend.name == "autograd"
    assert float((fused.flat.detach() - reference.flat.detach()).abs().max()) < 1e-10
    assert float((fused.flat.detach() - _stack(shape, config).flat.detach()).abs().max()) > 1e-3  # it learnt
