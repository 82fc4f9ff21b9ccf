"""The simulator file of any dialogue domain (issue 24): a core with documented defaults, the Quiz's parts as
its optional `quiz:` extension, and `hmarl init`, which writes a domain's simulator, gesture and experiment
files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from hmarl.cli import main
from hmarl.domain.loader import load_domain
from hmarl.errors import DomainError
from hmarl.paths import CONFIGS
from hmarl.runs.scaffold import LEARNERS
from hmarl.sim.config import DEFAULTS, load_sim_config
from hmarl.sim.make import make_simulator
from hmarl.sim.quiz import QuizUserSimulator
from tests.tiny import tiny, write

ORDERS = {
    "domain": "orders",
    "variables": {"Order": ["none", "coffee", "tea"], "Served": ["no", "yes"], "Conf": [None, 0.5, 1.0]},
    "confidence": "Conf",
    "nonverbal_actions": {"Wave": "waves", "Point": "points", "None": "makes no gesture"},
    "user_acts": {"coffee": "A coffee, please.", "tea": "Tea.", "ack": "Okay.", "leave": "Bye."},
    "user_initiatives": {"leave": {"when": {"Served": "no"}, "effects": {"Served": "yes"}}},
    "verbal_actions": {
        "Request(Order)": {
            "say": "What would you like?",
            "responses": {"coffee": {"Order": "coffee"}, "tea": {"Order": "tea"}},
        },
        "Serve(Order)": {"say": "Here you are.", "effects": {"Served": "yes"}},
    },
    "subtasks": {
        "root": {
            "id": [0, 0],
            "variables": ["Order", "Served"],
            "verbal": ["Request(Order)", "Serve(Order)"],
            "nonverbal": ["Wave", "Point", "None"],
            "terminal": {"Served": "yes"},
            "constraints": [
                {"when": {"Order": "none"}, "verbal": ["Request(Order)"], "nonverbal": ["Wave", "None"]},
                {
                    "when": {"Order": ["coffee", "tea"]},
                    "verbal": ["Serve(Order)"],
                    "nonverbal": ["Point", "None"],
                },
            ],
        }
    },
    "reward": {"terminal": 10, "repeated_state": -10, "imitation": 1},
}


@pytest.fixture
def orders(tmp_path: Path) -> Path:
    path = tmp_path / "orders.yaml"
    path.write_text(yaml.safe_dump(ORDERS, sort_keys=False))
    return path


def test_a_one_line_simulator_file_is_a_neutral_simulator(tmp_path: Path, orders: Path) -> None:
    sim = tmp_path / "users.yaml"
    sim.write_text("domain: orders.yaml\n")
    config = load_sim_config(sim)
    assert config.quiz is None and config.intuitive_gestures is None
    assert (config.speech_error, config.good_confidence) == (0.2, (6.0, 2.0))
    assert (config.conformity, config.expressiveness) == (DEFAULTS["users.conformity"], (0.6, 0.95))
    # An act is answered uniformly with the replies it expects; one that expects none is acknowledged (the act
    # no action expects and that is no initiative); no gesture in reaction; own preferences uniform.
    assert config.verbal_responses["Request(Order)"] == (("coffee", 0.5), ("tea", 0.5))
    assert config.verbal_responses["default"] == (("ack", 1.0),)
    assert config.gesture_responses == {"default": (("None", 1.0),)}
    assert config.preferred_gestures["default"] == tuple((g, 1 / 3) for g in ("Wave", "Point", "None"))
    assert config.initiatives == {} and config.names == ("user",)
    simulator = make_simulator(config)
    assert type(simulator) is not QuizUserSimulator
    rng = np.random.default_rng(0)
    user = simulator.new_user(rng)
    assert "p_correct_with_answers" not in user.as_dict() and user.initiatives == (0.0,)
    domain = config.domain
    replies = {simulator.respond(user, domain.initial_state(), 0, 0, rng).act for _ in range(200)}
    assert replies == {"coffee", "tea"}


def test_the_quiz_extension_is_a_section_of_its_own(tmp_path: Path, orders: Path) -> None:
    sim = tmp_path / "users.yaml"
    # `answer` is the Quiz extension's pseudo-act: outside it, an unknown outcome; the Quiz's keys at the top
    # name the section they belong to.
    sim.write_text(
        "domain: orders.yaml\nquestions: q.yaml\nverbal_responses:\n  Request(Order): {answer: 1.0}\n"
        "users:\n  p_correct_with_answers: [0.5, 0.9]\n"
    )
    with pytest.raises(DomainError) as caught:
        load_sim_config(sim)
    found = {(e.key, e.message.split(":")[0]) for e in caught.value.every()}
    assert found == {
        ("questions", "a key of the Quiz extension"),
        ("users.p_correct_with_answers", "a key of the Quiz extension"),
        ("verbal_responses.Request(Order).answer", "unknown outcome 'answer'"),
    }
    sim.write_text("domain: orders.yaml\nquiz: {questions: q.yaml}\n")
    with pytest.raises(DomainError) as caught:
        load_sim_config(sim)
    missing = {e.key for e in caught.value.every()}
    assert {"quiz.new_question_when", "quiz.robot_accuracy", "quiz.p_correct_with_answers"} <= missing


def test_init_writes_files_that_train_as_written(
    tmp_path: Path, orders: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "orders_files"
    assert main(["init", str(orders), "--out", str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(
        [
            "orders_users.yaml",
            "orders_handcoded_gestures.yaml",
            *(f"orders_{learner}.yaml" for learner in LEARNERS),
        ]
    )
    for path in out.iterdir():  # every value commented
        for line in path.read_text().splitlines():
            value = line.split("#")[0].strip()
            if value and not value.endswith(":"):
                assert "#" in line, (path.name, line)
    config = load_sim_config(out / "orders_users.yaml")
    assert config.intuitive_gestures is not None and config.initiatives == {"leave": (0.0, 0.0)}
    capsys.readouterr()
    for learner in LEARNERS:
        run = tmp_path / f"run_{learner}"
        experiment = out / f"orders_{learner}.yaml"
        assert main(["train", str(experiment), "--episodes", "20", "--out", str(run)]) == 0, learner
        assert (
            (run / "episodes.csv").read_text().splitlines()[0].startswith("episode,reward,length,terminal,")
        )
    assert main(["init", str(orders), "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    (out / "orders_users.yaml").write_text("broken")
    (out / "mine.txt").write_text("kept")
    assert main(["init", str(orders), "--out", str(out), "--force"]) == 0
    assert load_sim_config(out / "orders_users.yaml").domain.name == "orders"
    assert (out / "mine.txt").read_text() == "kept"


def test_init_refuses_a_domain_bound_to_an_environment(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["init", str(CONFIGS / "domains" / "taxi.yaml"), "--out", str(tmp_path / "taxi")]) == 2
    error = capsys.readouterr().err
    assert "environment" in error and "Taxi" in error and not (tmp_path / "taxi").exists()


def test_init_of_a_minimal_domain_with_one_user_act(tmp_path: Path) -> None:
    """tests/tiny.py's domain: one user act, no replies, no initiatives."""
    domain = write(tmp_path, tiny())
    out = tmp_path / "tiny_files"
    assert main(["init", str(domain), "--out", str(out)]) == 0
    config = load_sim_config(out / "tiny_users.yaml")
    assert config.verbal_responses == {"default": (("ok", 1.0),)}
    assert load_domain(domain).name == "tiny"
