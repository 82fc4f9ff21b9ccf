"""A dialogue domain of one's own (issue 24): its reward's parts are its own, so a domain without answers
shows no `correct_answer` in what training, evaluation and simulation write and print."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from hmarl.cli import main
from hmarl.paths import CONFIGS, QUIZ_DOMAIN, QUIZ_USERS


@pytest.mark.slow
def test_a_domain_without_answers_shows_no_correct_answer(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    quiz_reward = yaml.safe_load(QUIZ_DOMAIN.read_text())["reward"]
    domain = tmp_path / "no_answers.yaml"
    reward = {key: value for key, value in quiz_reward.items() if key != "events"}
    domain.write_text(
        yaml.safe_dump({"extends": str(QUIZ_DOMAIN), "domain": "quiz_no_answers", "reward": reward})
    )
    experiment = yaml.safe_load((CONFIGS / "experiments" / "quiz_joint_tabular.yaml").read_text())
    experiment["env"] = {**experiment["env"], "domain": str(domain), "sim": str(QUIZ_USERS)}
    path = tmp_path / "experiment.yaml"
    path.write_text(yaml.safe_dump(experiment))
    out = tmp_path / "run"
    assert (
        main(["train", str(path), "--episodes", "30", "--set", "train.log_every=5", "--out", str(out)]) == 0
    )
    header = (out / "episodes.csv").read_text().splitlines()[0].split(",")
    assert header == [
        "episode",
        "reward",
        "length",
        "terminal",
        "repeated_state",
        "imitation",
        "terminals",
        "repeated_states",
        "imitations",
        "truncated",
    ]
    tags = EventAccumulator(str(out)).Reload().Tags()["scalars"]
    assert any("imitation" in tag for tag in tags) and not any("correct_answer" in tag for tag in tags)
    capsys.readouterr()
    assert main(["evaluate", str(out), "--episodes", "3"]) == 0
    assert main(["simulate", "--domain", str(domain), "--sim", str(QUIZ_USERS), "--seed", "1"]) == 0
    printed = capsys.readouterr().out
    assert "correct_answer" not in printed and "answer +" not in printed
    assert "imitation" in printed and "(terminal +" in printed
