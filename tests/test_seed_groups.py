"""K seeds of one configuration in one process (`hmarl train CONFIG --seeds ...`): each seed's run directory is
the single run's, byte for byte, and a killed group resumes to the uninterrupted one."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import pytest

from hmarl.cli import main
from hmarl.cli.train import parse_seeds
from hmarl.config import load_experiment, parse_override
from hmarl.errors import ConfigError
from hmarl.evaluation import evaluate
from hmarl.paths import CONFIGS
from hmarl.training import seed_run, train, train_seeds
from tests.test_resume import CASES, command

EXPERIMENTS = CONFIGS / "experiments"


@pytest.mark.parametrize("kind", ["tabular", "neural"])
def test_each_seed_of_a_group_is_its_single_run(kind: str, tmp_path: Path) -> None:
    experiment, settings = CASES[kind]
    overrides = [("train.episodes", 120 if kind == "tabular" else 40, "test")]
    overrides += [(*parse_override(setting), "test") for setting in settings[1:]]
    config = load_experiment(experiment, overrides=overrides)
    seeds = [2, 0, 5]
    results = train_seeds(config, seeds=seeds, out=tmp_path / "group")
    assert [r.out.name for r in results] == [seed_run(tmp_path / "group", config, s).name for s in seeds]
    for seed, result in zip(seeds, results, strict=True):
        alone = train(config, out=tmp_path / f"alone{seed}", seed=seed)
        assert (result.out / "episodes.csv").read_bytes() == (alone.out / "episodes.csv").read_bytes()
        assert evaluate(result.out, episodes=3).mean_reward == evaluate(alone.out, episodes=3).mean_reward
    with pytest.raises(ConfigError, match="is a group of seeds' runs: give one of its runs"):
        evaluate(tmp_path / "group")


def test_a_killed_group_resumes_to_the_uninterrupted_one(tmp_path: Path) -> None:
    experiment = EXPERIMENTS / "quiz_joint_tabular.yaml"
    sets = ["--set", "train.checkpoint_every=200", "--episodes", "2000"]
    reference = tmp_path / "reference"
    assert main(["train", str(experiment), "--seeds", "0-2", *sets, "--out", str(reference)]) == 0
    group = tmp_path / "group"
    killed = subprocess.Popen(
        command("train", str(experiment), "--seeds", "0-2", *sets, "--out", str(group)),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    members = [group / f"quiz_joint_tabular__tabular__{seed}" for seed in range(3)]
    while killed.poll() is None and not all(
        list((m / "checkpoints").glob("episode-*.json")) for m in members
    ):
        time.sleep(0.005)
    killed.kill()
    killed.wait()
    assert not all((m / "qtables.json").exists() for m in members), "killed before the end"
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
