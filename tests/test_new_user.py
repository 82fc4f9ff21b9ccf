"""What a new user hit (issue 24, section 5), each a test that failed before its fix: numbers as a person writes
them, a setting of the learner the run does not use, a start that fails, and diagnoses that name the real
trouble. Each bad input ends with exit code 2 and one line naming what is wrong."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from hmarl.cli import main
from hmarl.paths import CONFIGS, QUIZ_USERS
from hmarl.runs.config import load_experiment, parse_override

EXPERIMENTS = CONFIGS / "experiments"
TABULAR = EXPERIMENTS / "quiz_joint_tabular.yaml"
NEURAL = EXPERIMENTS / "quiz_joint_neural.yaml"


def one_line_error(capsys: pytest.CaptureFixture[str], *args: str) -> str:
    assert main(list(args)) == 2
    error = capsys.readouterr().err
    assert len(error.strip().splitlines()) == 1 and "Traceback" not in error, error
    return error


def test_numbers_with_an_exponent_read_as_numbers(tmp_path: Path) -> None:
    """`3e-4` (the example of `hmarl train --help`) and `1e3` read as YAML 1.2 and a person read them, in `--set`
    and in a file; a whole number written so is a whole number."""
    assert parse_override("agent.neural.lr=3e-4") == ("agent.neural.lr", 3e-4)
    given = [
        (*parse_override(text), f"--set {text}") for text in ("agent.neural.lr=3e-4", "train.episodes=1e3")
    ]
    config = load_experiment(NEURAL, overrides=given)
    assert config.agent.neural.lr == 3e-4 and config.train.episodes == 1000
    raw = yaml.safe_load(NEURAL.read_text())
    raw["env"] = {**raw["env"], "domain": str(CONFIGS / "domains" / "quiz.yaml"), "sim": str(QUIZ_USERS)}
    raw["agent"]["neural"].update(lr="LR", target_rate="RATE")
    path = tmp_path / "neural.yaml"
    path.write_text(yaml.safe_dump(raw).replace("LR", "5e-4").replace("RATE", "-1E-2"))
    with pytest.raises(ValueError, match="target_rate"):  # a number, so its range is what is wrong
        load_experiment(path)
    path.write_text(yaml.safe_dump(raw).replace("LR", "5e-4").replace("RATE", "2E-2"))
    config = load_experiment(path)
    assert (config.agent.neural.lr, config.agent.neural.target_rate) == (5e-4, 2e-2)


def test_the_help_texts_example_override_trains(tmp_path: Path) -> None:
    assert (
        main(
            ["train", str(NEURAL), "--set", "agent.neural.lr=3e-4", "--episodes", "2", "--out", str(tmp_path)]
        )
        == 0
    )
    assert "lr: 0.0003" in (tmp_path / "config.yaml").read_text()


@pytest.mark.parametrize(
    ("experiment", "setting", "unused"),
    [(TABULAR, "agent.neural.lr=0.01", "neural"), (NEURAL, "agent.tabular.alpha=0.5", "tabular")],
)
def test_a_setting_of_the_learner_the_run_does_not_use_is_refused(
    experiment: Path, setting: str, unused: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    error = one_line_error(capsys, "train", str(experiment), "--set", setting, "--out", str(out))
    assert f"--set {setting}" in error and f"sets the {unused} learner" in error
    assert not out.exists()
    # Switching the learner on the command line makes the other group the one used.
    kind = "neural" if unused == "neural" else "tabular"
    config = load_experiment(
        experiment, overrides=[("agent.kind", kind, "--set"), (*parse_override(setting), "--set")]
    )
    assert config.agent.kind == kind
