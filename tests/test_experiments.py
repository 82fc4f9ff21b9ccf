"""The experiment engine's one plan-file path: a killed comparison resumes to the uninterrupted one, and a
plan file that is not one is refused in one line naming the file, the key and the value."""

from __future__ import annotations

import json
import subprocess
import time
from pathlib import Path

import pytest

from hmarl.cli import main
from hmarl.paths import QUIZ_DOMAIN, QUIZ_USERS
from tests.test_resume import command
from tests.test_study import wait_for_the_workers


def experiment(directory: Path, name: str, nonverbal: str) -> Path:
    """A small tabular experiment that checkpoints every 50 episodes."""
    file = directory / f"{name}.yaml"
    file.write_text(
        f"experiment: {name}\nenv: {{domain: {QUIZ_DOMAIN}, sim: {QUIZ_USERS}}}\n"
        f"agent: {{kind: tabular, nonverbal: {nonverbal}}}\ntrain: {{episodes: 400, checkpoint_every: 50}}\n",
        encoding="utf-8",
    )
    return file


@pytest.mark.slow
def test_a_killed_comparison_resumes_to_the_uninterrupted_one(tmp_path: Path) -> None:
    files = [str(experiment(tmp_path, "joint", "joint")), str(experiment(tmp_path, "verbal", "verbal_only"))]
    args = ["compare", *files, "--seeds", "2", "--workers", "2"]
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    assert main([*args, "--out", str(whole)]) == 0
    process = subprocess.Popen(command(*args, "--out", str(killed)), stdout=subprocess.DEVNULL)
    while process.poll() is None and len(list(killed.glob("*/checkpoints/episode-*"))) < 4:
        time.sleep(0.005)
    process.kill()
    process.wait()
    wait_for_the_workers(killed)
    assert not (killed / "results.json").exists(), "killed before the end"
    assert main(["compare", "--resume", str(killed)]) == 0
    for run in sorted(path for path in whole.iterdir() if path.is_dir()):
        again = killed / run.name / "episodes.csv"
        assert again.read_bytes() == (run / "episodes.csv").read_bytes(), run.name
    results, expected = (json.loads((d / "results.json").read_text()) for d in (killed, whole))
    assert results == expected


def test_a_plan_file_that_is_not_one_is_refused_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "c"
    files = [str(experiment(tmp_path, "joint", "joint"))]
    assert (
        main(["compare", *files, "--seeds", "1", "--episodes", "5", "--workers", "1", "--out", str(out)]) == 0
    )
    capsys.readouterr()
    plan = out / "compare_plan.json"
    saved = json.loads(plan.read_text(encoding="utf-8"))
    for broken, naming in (
        ({**saved, "window": 0}, ["window", "0"]),
        ({**saved, "seeds": "three"}, ["seeds", "three"]),
        ({key: value for key, value in saved.items() if key != "episodes"}, ["episodes", "missing"]),
        ({**saved, "colour": "red"}, ["colour", "unknown key"]),
    ):
        plan.write_text(json.dumps(broken), encoding="utf-8")
        assert main(["compare", "--resume", str(out)]) == 2
        error = capsys.readouterr().err.strip()
        assert len(error.splitlines()) == 1 and str(plan) in error, error
        assert all(part in error for part in naming), error
    plan.write_text(json.dumps(saved), encoding="utf-8")
    assert main(["compare", *files, "--resume", str(out)]) == 2  # a resumed comparison is as it was planned
    assert "--resume" in capsys.readouterr().err
    assert main(["compare", *files, "--seeds", "1", "--episodes", "5", "--out", str(out)]) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(["compare", "--resume", str(out), "--workers", "1"]) == 0


def test_every_mistake_of_an_experiment_file_is_reported_in_one_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    file = tmp_path / "bad.yaml"
    file.write_text(
        f"experiment: bad\ncolour: red\nenv: {{domain: {QUIZ_DOMAIN}, sim: nope.yaml, max_steps: 0}}\n"
        "agent: {kind: tabular, tabular: {alpha: 3, epsilon: -1}}\ntrain: {episodes: many}\n",
        encoding="utf-8",
    )
    assert main(["train", str(file), "--out", str(tmp_path / "run")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    expected = [
        ("colour", "unknown key"),
        ("env.sim", "nope.yaml"),
        ("env.max_steps", "0"),
        ("agent.tabular.alpha", "3"),
        ("agent.tabular.epsilon", "-1"),
        ("train.episodes", "many"),
    ]
    assert len(lines) == len(expected), lines
    for line, (key, value) in zip(lines, expected, strict=True):
        assert line.startswith(f"hmarl: error: {file}: {key}: ") and value in line, line
    assert not (tmp_path / "run").exists()
