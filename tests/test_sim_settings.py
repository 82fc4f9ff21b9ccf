"""An experiment's `env.sim_settings`: keys of the simulator file laid over it (how a study varies the users'
conformity), checked as the file's keys are and named where they were given, and kept with the run."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from hmarl.cli import main
from hmarl.errors import DomainError
from hmarl.paths import CONFIGS
from hmarl.runs.config import load_experiment
from hmarl.runs.evaluation import load_run
from hmarl.runs.factory import make_env

TABULAR = CONFIGS / "experiments" / "quiz_joint_tabular.yaml"


def _users(conformity: list[float], seeds: range = range(6)) -> tuple[list[dict[str, int]], tuple[int, ...]]:
    """Each seed's user's preferred gestures with every user's conformity set, and the intuitive gestures."""
    given = "test"
    config = load_experiment(TABULAR, overrides=[("env.sim_settings.users.conformity", conformity, given)])
    assert config.env.sim_settings == {"users": {"conformity": conformity}}
    found = []
    intuitive: tuple[int, ...] = ()
    for seed in seeds:
        env: Any = make_env(config, seed=seed)
        env.reset(seed=seed)
        found.append(dict(env.user.preferred))
        intuitive = env.simulator._intuitive
    return found, intuitive


def test_conformity_one_makes_every_user_prefer_the_intuitive_gestures() -> None:
    users, intuitive = _users([1.0, 1.0])
    names = list(users[0])
    shared = [(name, gesture) for name, gesture in zip(names, intuitive, strict=True) if gesture >= 0]
    assert len(shared) > 10
    for preferred in users:
        assert all(preferred[name] == gesture for name, gesture in shared)
    unconforming, _ = _users([0.0, 0.0])
    departures = sum(preferred[name] != gesture for preferred in unconforming for name, gesture in shared)
    assert departures > len(shared)  # at conformity 0 preferences are the users' own, mostly not the file's


@pytest.mark.parametrize(
    ("settings", "key", "words"),
    [
        ({"users": {"conformity": [0.2, 1.5]}}, "env.sim_settings.users.conformity", "1.5"),
        ({"users": {"conformty": [0.2, 0.2]}}, "env.sim_settings.users.conformty", "unknown key"),
        ({"recognition": {"speech_error": -1}}, "env.sim_settings.recognition.speech_error", "-1"),
    ],
)
def test_a_wrong_sim_setting_is_named_in_the_experiment(
    settings: dict[str, Any], key: str, words: str, tmp_path: Path
) -> None:
    file = tmp_path / "experiment.yaml"
    text = TABULAR.read_text(encoding="utf-8").replace("../", f"{TABULAR.parent.parent}/")
    file.write_text(text, encoding="utf-8")
    config = load_experiment(file, overrides=[("env.sim_settings", settings, str(file))])
    with pytest.raises(DomainError) as raised:
        make_env(config, seed=0)
    mistakes = {(m.file, m.key) for m in raised.value.every()}
    assert (str(file), key) in mistakes, mistakes
    assert words in str(raised.value)


def test_a_sim_setting_is_not_a_mapping_of_names(tmp_path: Path) -> None:
    with pytest.raises(DomainError, match=r"env\.sim_settings"):
        load_experiment(TABULAR, overrides=[("env.sim_settings", [1, 2], "test")])


def test_a_run_keeps_its_sim_settings_for_evaluation_and_resume(tmp_path: Path) -> None:
    out = tmp_path / "run"
    code = main(
        [
            "train",
            str(TABULAR),
            "--episodes",
            "20",
            "--out",
            str(out),
            "--set",
            "env.sim_settings.users.conformity=[1, 1]",
        ]
    )
    assert code == 0
    config = load_run(out).config
    assert config.env.sim_settings == {"users": {"conformity": [1, 1]}}
    assert main(["evaluate", str(out), "--episodes", "3"]) == 0
