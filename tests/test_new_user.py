"""What a new user hit (issue 24, section 5), each a test that failed before its fix: numbers as a person
writes them, a setting of the learner the run does not use, a start that fails, diagnoses that name the real
trouble, and what `hmarl play` did not understand. Each bad input ends with exit code 2 and one line naming
what is wrong."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from hmarl.cli import main
from hmarl.paths import CONFIGS, QUIZ_USERS, SHIPPED_POLICY
from hmarl.play.person import PersonUser, _lookup
from hmarl.play.understanding import EXPECTED, Expecting, Understood, understand
from hmarl.runs.config import load_experiment, parse_override
from hmarl.sim.config import load_sim_config
from tests.sims import quiz_of

EXPERIMENTS = CONFIGS / "experiments"
TABULAR = EXPERIMENTS / "quiz_joint_tabular.yaml"
NEURAL = EXPERIMENTS / "quiz_joint_neural.yaml"


def one_line_error(capsys: pytest.CaptureFixture[str], *args: str) -> str:
    assert main(list(args)) == 2
    error = capsys.readouterr().err
    assert len(error.strip().splitlines()) == 1 and "Traceback" not in error, error
    return error


def test_numbers_with_an_exponent_read_as_numbers(tmp_path: Path) -> None:
    """`3e-4` (the example of `hmarl train --help`) and `1e3` read as YAML 1.2 and a person read them, in
    `--set` and in a file; a whole number written so is a whole number."""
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


def _broken_simulator(tmp_path: Path) -> Path:
    """The tabular experiment with a simulator file that has a mistake (found only when the run starts)."""
    sim = yaml.safe_load(QUIZ_USERS.read_text())
    sim["quiz"]["questions"] = str(QUIZ_USERS.parent / sim["quiz"]["questions"])
    sim["users"]["intuitive_gestures"] = str(QUIZ_USERS.parent / sim["users"]["intuitive_gestures"])
    sim["domain"] = str(QUIZ_USERS.parent / sim["domain"])
    sim["recognition"]["speech_error"] = 1.5
    (tmp_path / "users.yaml").write_text(yaml.safe_dump(sim))
    raw: dict[str, Any] = yaml.safe_load(TABULAR.read_text())
    raw["env"] = {**raw["env"], "domain": str(CONFIGS / "domains" / "quiz.yaml"), "sim": "users.yaml"}
    experiment = tmp_path / "experiment.yaml"
    experiment.write_text(yaml.safe_dump(raw))
    return experiment


@pytest.mark.parametrize("seeds", [None, "0-1"])
def test_a_run_that_fails_to_start_leaves_nothing_that_refuses_its_retry(
    seeds: str | None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    experiment = _broken_simulator(tmp_path)
    out = tmp_path / "run"
    command = ["train", str(experiment), "--episodes", "5", "--out", str(out)]
    command += ["--seeds", seeds] if seeds else []
    for _ in range(2):
        error = one_line_error(capsys, *command)
        assert "recognition.speech_error" in error and "already holds a run" not in error
    assert not out.exists() or not any(p.name in ("config.yaml", "run.json") for p in out.rglob("*"))
    # A directory that was there before stays, empty of run files.
    out.mkdir(exist_ok=True)
    one_line_error(capsys, *command)
    assert out.is_dir()


def test_evaluating_an_experiment_file_says_to_train_it_first(capsys: pytest.CaptureFixture[str]) -> None:
    error = one_line_error(capsys, "evaluate", str(TABULAR))
    assert "is an experiment file, not a run" in error and "hmarl train" in error


@pytest.mark.parametrize("size", [0, 10, 5000])
def test_a_truncated_weights_file_says_so(
    size: int, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert (
        main(
            ["train", str(NEURAL), "--episodes", "2", "--set", "train.checkpoint_every=1", "--out", str(out)]
        )
        == 0
    )
    weights = out / "weights.pt"
    weights.write_bytes(weights.read_bytes()[:size])
    error = one_line_error(capsys, "evaluate", str(out), "--episodes", "2")
    assert "weights.pt: truncated or corrupt" in error and f"({size} bytes" in error
    assert "Errno" not in error and "internal miniz error" not in error


def test_a_corrupt_last_checkpoint_names_the_intact_one_and_resumes_from_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    settings = ["--set", "train.checkpoint_every=10", "--set", "train.keep_checkpoints=3"]
    assert main(["train", str(TABULAR), "--episodes", "30", *settings, "--out", str(out)]) == 0
    expected = (out / "episodes.csv").read_bytes()
    last = sorted((out / "checkpoints").glob("episode-*.json"))[-1]
    last.write_text('{"episode": 3')  # cut off
    error = one_line_error(capsys, "train", "--resume", str(out))
    assert str(last) in error and "episode-00000020.json" in error and "--last-intact" in error
    assert main(["train", "--resume", str(out), "--last-intact"]) == 0
    assert (out / "episodes.csv").read_bytes() == expected  # the episodes since, redone to the same bits
    for checkpoint in (out / "checkpoints").glob("episode-*.json"):
        checkpoint.write_text("")
    error = one_line_error(capsys, "train", "--resume", str(out), "--last-intact")
    assert "no earlier checkpoint is intact" in error


def test_evaluate_with_no_run_says_what_it_evaluated(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["evaluate", "--episodes", "2"]) == 0
    printed = capsys.readouterr().out
    assert f"greedy policy of the policy that ships ({SHIPPED_POLICY}" in printed
    assert main(["evaluate", str(SHIPPED_POLICY), "--episodes", "2"]) == 0
    assert f"greedy policy of {SHIPPED_POLICY}:" in capsys.readouterr().out


def test_a_resumed_runs_summary_is_named_after_its_experiment(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "some-directory"
    settings = ["--set", "train.checkpoint_every=10"]
    assert main(["train", str(TABULAR), "--episodes", "20", *settings, "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["train", "--resume", str(out), "--episodes", "30"]) == 0
    assert capsys.readouterr().out.startswith("quiz_joint_tabular: 30 episodes")


class _Lines:
    """A person who types the given lines, and a robot whose notes are kept."""

    def __init__(self, *lines: str) -> None:
        self.lines = list(lines)
        self.notes: list[str] = []
        self.gestures_asked = 0

    def speech(self, prompt: str) -> str:
        return self.lines.pop(0)

    def gesture(self, prompt: str) -> str:
        self.gestures_asked += 1
        return self.lines.pop(0)

    def say(self, text: str) -> None: ...

    def gesture_made(self, name: str, description: str) -> None: ...

    def note(self, text: str) -> None:
        self.notes.append(text)


def _person(*lines: str) -> tuple[PersonUser, _Lines]:
    typed = _Lines(*lines)
    robot = type("Robot", (), {"say": typed.say, "gesture": typed.gesture_made, "note": typed.note})()
    return PersonUser(load_sim_config(QUIZ_USERS), robot, typed), typed


YES_NO = Expecting(frozenset({"yes", "no"}))


def test_play_understands_bye_and_contractions_without_their_apostrophe() -> None:
    after_goodbye = Expecting(frozenset({"ack"}))
    assert understand("bye", after_goodbye) == Understood("ack", EXPECTED)
    assert understand("Goodbye!", after_goodbye) == Understood("ack", EXPECTED)
    assert understand("bye", Expecting(frozenset({"yes", "no", "stop"}))) == Understood("stop", EXPECTED)
    for typed, written in (
        ("lets go", "let's go"),
        ("I dont know", "I don't know"),
        ("thats right", "that's right"),
    ):
        for expecting in (
            YES_NO,
            after_goodbye,
            Expecting(frozenset({"feedback_correct", "feedback_incorrect"})),
        ):
            assert understand(typed, expecting) == understand(written, expecting), (typed, expecting)
    assert understand("lets go", after_goodbye) == Understood("ack", EXPECTED)


def test_an_empty_line_is_an_acknowledgement_or_asked_again_without_using_a_try() -> None:
    rng = np.random.default_rng(0)
    user, _ = _person("", "   ", "qwerty", "zxcv", "yes")
    understood, texts, gesture = user._understood(YES_NO, rng)
    assert understood == Understood("yes", EXPECTED) and len(texts) == 5 and gesture is None
    user, _ = _person("")
    understood, _, _ = user._understood(Expecting(frozenset({"ack", "yes"})), rng)
    assert understood == Understood("ack", EXPECTED)


def test_speech_and_gesture_on_one_line() -> None:
    rng = np.random.default_rng(0)
    user, typed = _person("yes [nod yes]")
    understood, _, gesture = user._understood(YES_NO, rng)
    assert understood.act == "yes" and gesture == user.gesture_index("NodYes")
    user, typed = _person("ok [3]")
    assert user._understood(Expecting(frozenset({"ack"})), rng)[2] == 2
    user, typed = _person("no [juggle]")  # no such gesture: said, and the menu will ask
    understood, _, gesture = user._understood(YES_NO, rng)
    assert understood.act == "no" and gesture is None and any("juggle" in note for note in typed.notes)


def test_a_persons_question_is_not_taken_for_a_bank_question_by_its_function_words() -> None:
    bank = quiz_of(load_sim_config(QUIZ_USERS)).questions
    assert _lookup(bank, "What is the capital of Italy", ("Rome", "Milan", "Turin")) is None
    assert _lookup(bank, "What is the capital of Italy") is None
    found = _lookup(bank, "what's the capital of France", ("Madrid", "Paris", "Rome"))
    assert found is not None and found.answer == "Paris"
    assert _lookup(bank, "What is the capital of France", ("Rome", "Milan")) is None  # its answer not offered


def test_a_refused_comparison_leaves_no_default_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    error = one_line_error(capsys, "compare", str(TABULAR), str(TABULAR), "--seeds", "1")
    assert "given twice" in error
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())
