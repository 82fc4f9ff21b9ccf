"""K seeds of one configuration in one process (`hmarl train CONFIG --seeds ...`): each seed's run directory
is the single run's, byte for byte, and a killed group resumes to the uninterrupted one."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path
from typing import Any

import pytest

from hmarl.cli import main
from hmarl.cli.common import parse_seeds
from hmarl.errors import ConfigError
from hmarl.paths import CONFIGS
from hmarl.runs.config import load_experiment, parse_override
from hmarl.runs.directory import run_label, seed_run
from hmarl.runs.evaluation import evaluate
from hmarl.runs.training import train, train_seeds
from tests.test_neural import same_state
from tests.test_resume import CASES, command

EXPERIMENTS = CONFIGS / "experiments"


KINDS = [("tabular", None), ("neural", "fused"), ("neural", "autograd")]
"""The learners, the neural one on either backend."""


@pytest.mark.parametrize(("kind", "backend"), KINDS)
def test_each_seed_of_a_group_is_its_single_run(kind: str, backend: str | None, tmp_path: Path) -> None:
    experiment, settings = CASES[kind]
    overrides: list[tuple[str, Any, str]] = [("train.episodes", 120 if kind == "tabular" else 40, "test")]
    overrides += [(*parse_override(setting), "test") for setting in settings[1:]]
    if backend is not None:
        overrides.append(("agent.neural.backend", backend, "test"))
    config = load_experiment(experiment, overrides=overrides)
    seeds = [2, 0, 5]
    results = train_seeds(config, seeds=seeds, out=tmp_path / "group")
    assert [r.out.name for r in results] == [
        seed_run(tmp_path / "group", run_label(config), s).name for s in seeds
    ]
    for seed, result in zip(seeds, results, strict=True):
        alone = train(config, out=tmp_path / f"alone{seed}", seed=seed)
        assert (result.out / "episodes.csv").read_bytes() == (alone.out / "episodes.csv").read_bytes()
        assert evaluate(result.out, episodes=3).mean_reward == evaluate(alone.out, episodes=3).mean_reward
    with pytest.raises(ConfigError, match="is a group of seeds' runs: give one of its runs"):
        evaluate(tmp_path / "group")


@pytest.mark.slow
def test_neural_seeds_in_float64_learn_in_a_batch_as_alone_for_300_episodes(tmp_path: Path) -> None:
    """The issue's equivalence check: in float64 the batched updates of three seeds give each seed the single
    run's episodes byte for byte, and the same weights at the end (measured: no divergence at all, in float32
    either, since a seed's row of each batched operation is computed as that seed's operation alone)."""
    experiment, settings = CASES["neural"]
    overrides = [("train.episodes", 300, "test"), ("agent.neural.dtype", "float64", "test")]
    overrides += [(*parse_override(setting), "test") for setting in settings[1:]]
    config = load_experiment(experiment, overrides=overrides)
    seeds = [0, 1, 2]
    together = train_seeds(config, seeds=seeds, out=tmp_path / "group")
    for seed, result in zip(seeds, together, strict=True):
        alone = train(config, out=tmp_path / f"alone{seed}", seed=seed)
        assert (result.out / "episodes.csv").read_bytes() == (alone.out / "episodes.csv").read_bytes()
        state = result.learner.state_dict()
        assert sum(part["updates"] for part in state["subtasks"].values()) > 1000
        assert same_state(state, alone.learner.state_dict())


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "backend"), KINDS)
def test_a_killed_group_resumes_to_the_uninterrupted_one(
    kind: str, backend: str | None, tmp_path: Path
) -> None:
    """SIGKILL once every seed has a checkpoint: the seeds resume from checkpoints at different episodes (for
    the neural learner, at different positions of their update clocks) and end as the uninterrupted group."""
    experiment, settings = CASES[kind]
    sets = [part for setting in settings[1:] for part in ("--set", setting)]
    if backend is not None:
        sets += ["--set", f"agent.neural.backend={backend}"]
    sets += ["--episodes", "2000" if kind == "tabular" else "300"]
    if kind == "tabular":
        sets += ["--set", "train.checkpoint_every=200"]
    reference = tmp_path / "reference"
    assert main(["train", str(experiment), "--seeds", "0-2", *sets, "--out", str(reference)]) == 0
    group = tmp_path / "group"
    killed = subprocess.Popen(
        command("train", str(experiment), "--seeds", "0-2", *sets, "--out", str(group)),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    name = experiment.stem
    members = [group / f"{name}__{kind}__{seed}" for seed in range(3)]
    while killed.poll() is None and not all(list((m / "checkpoints").glob("episode-*.*")) for m in members):
        time.sleep(0.005)
    killed.kill()
    killed.wait()
    final = "qtables.json" if kind == "tabular" else "weights.pt"
    assert not all((m / final).exists() for m in members), "killed before the end"
    assert main(["train", "--resume", str(group)]) == 0
    for member in members:
        expected = reference / member.name / "episodes.csv"
        assert (member / "episodes.csv").read_bytes() == expected.read_bytes(), member.name


@pytest.mark.parametrize(
    ("spec", "seeds"), [("0-3", [0, 1, 2, 3]), ("0,3,7", [0, 3, 7]), ("5", [5]), ("0-2,9", [0, 1, 2, 9])]
)
def test_seed_specs(spec: str, seeds: list[int]) -> None:
    assert parse_seeds(spec) == seeds


@pytest.mark.parametrize("spec", ["3-1", "a", "1,1", "-2", ""])
def test_a_bad_seed_spec_is_one_line(spec: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ConfigError, match="--seeds"):
        parse_seeds(spec)
    assert main(["train", str(EXPERIMENTS / "quiz_joint_tabular.yaml"), "--seeds", spec]) == 2
    assert "--seeds" in capsys.readouterr().err
