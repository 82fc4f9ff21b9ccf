"""The second shipped domain, the museum guide (docs/museum-guide.md): every command runs on it, and nothing
it shows speaks of the Quiz."""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import pytest

from hmarl.cli import main
from hmarl.domain.baselines import handcoded
from hmarl.domain.loader import load_domain
from hmarl.paths import CONFIGS
from hmarl.sim.config import load_sim_config
from tests.person_script import ScriptedPerson, Stdin
from tests.test_baselines import every_allowed_set

DOMAIN = CONFIGS / "domains" / "museum_guide.yaml"
USERS = CONFIGS / "sim" / "museum_guide_users.yaml"
EXPERIMENTS = CONFIGS / "experiments"
VISITOR = [
    ("what is your name", "I am Ada"),
    ("may i ask your name", "Ada"),
    ("did not catch your name", "Ada"),
    ("did you say", "yes"),
    ("paintings or", "the sculptures, please"),
    ("understand you right", "yes"),
    ("question about it", "who made it?"),
    ("next one", "yes"),
    ("enjoy the tour", "yes"),
]
"""A visitor's replies, by what the robot said last."""
QUIZ_WORDS = ("correct_answer", "answer +", "Quiz", "quiz")


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("museum") / "run"
    experiment = EXPERIMENTS / "museum_guide_joint_tabular.yaml"
    assert main(["train", str(experiment), "--episodes", "400", "--seed", "1", "--out", str(out)]) == 0
    return out


def test_the_domain_has_three_levels_and_gestures_its_visitors_prefer() -> None:
    domain = load_domain(DOMAIN)
    assert len({s.level for s in domain.subtasks}) == 3
    sim = load_sim_config(USERS)
    assert sim.quiz is None and sim.intuitive_gestures is not None
    own = {situation for situation in sim.preferred_gestures if situation != "default"}
    assert {"Salutation", "Provide", "Request"} <= own
    restriction = handcoded(domain, CONFIGS / "baselines" / "museum_guide_handcoded_gestures.yaml")
    for subtask, allowed in every_allowed_set(domain):  # each hand-coded gesture is allowed with its act
        for verbal_slot, nonverbal_slot in restriction.restrict(subtask, allowed):
            if verbal_slot < len(subtask.verbal):
                assert subtask.nonverbal[nonverbal_slot] == restriction.gestures[subtask.verbal[verbal_slot]]


def test_train_evaluate_and_simulate_show_the_domains_own_reward(
    run: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    header = (run / "episodes.csv").read_text().splitlines()[0]
    assert header.startswith("episode,reward,length,enjoyed,terminal,repeated_state,imitation,enjoyeds,")
    capsys.readouterr()
    assert main(["evaluate", str(run), "--episodes", "20"]) == 0
    assert main(["simulate", "--policy", str(run), "--seed", "2"]) == 0
    assert main(["simulate", "--domain", str(DOMAIN), "--sim", str(USERS), "--seed", "3"]) == 0
    printed = capsys.readouterr().out
    assert "enjoyed" in printed and "Welcome to the museum!" in printed
    assert not any(word in printed for word in QUIZ_WORDS), printed


def test_a_visitor_plays_a_tour(run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    screen = io.StringIO()
    monkeypatch.setattr(sys, "stdout", screen)
    monkeypatch.setattr(sys, "stdin", Stdin(ScriptedPerson(screen, limit=200, answers=VISITOR)))
    transcript = tmp_path / "tour.jsonl"
    code = main(["play", str(run), "--transcript", str(transcript), "--seed", "0"])
    monkeypatch.undo()
    assert code == 0, screen.getvalue()
    lines = [json.loads(line) for line in transcript.read_text().splitlines()]
    understood = {line["parsed_act"] for line in lines}
    assert {"name", "sculptures"} <= understood, screen.getvalue()
    assert lines[0]["value"] == "Ada" and all(line["attempts"] == 1 for line in lines)
    assert any(line["reward_components"]["imitation"] for line in lines)
    assert set(lines[0]["reward_components"]) == {"enjoyed", "terminal", "repeated_state", "imitation"}
    assert not any(word in screen.getvalue() for word in ("correct_answer", "Quiz"))


def test_compare_and_a_small_study(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    files = [str(EXPERIMENTS / f"museum_guide_{name}.yaml") for name in ("joint_tabular", "handcoded")]
    out = tmp_path / "compare"
    assert (
        main(["compare", *files, "--seeds", "2", "--episodes", "150", "--window", "50", "--out", str(out)])
        == 0
    )
    assert "museum_guide_joint_tabular" in capsys.readouterr().out
    study = tmp_path / "study"
    arguments = ["--readings", "default,response", "--learners", "tabular_joint,tabular_handcoded"]
    assert (
        main(
            [
                "study",
                "--domain",
                "museum_guide",
                *arguments,
                "--seeds",
                "2",
                "--episodes",
                "150",
                "--out",
                str(study),
            ]
        )
        == 0
    )
    results = json.loads((study / "study.json").read_text())
    assert results["plan"]["domain"] == "museum_guide" and set(results["readings"]) == {"default", "response"}
    row = results["readings"]["default"]["learners"]["tabular_joint"]
    assert set(row["components"]) == {"enjoyed", "terminal", "repeated_state", "imitation"}
    assert (
        "aware" in results["skipped"]["readings"]
        and "seen_gesture" in results["skipped"]["readings"]["aware"]
    )
    markdown = (study / "study.md").read_text()
    assert "Skipped readings: `aware`" in markdown and "correct_answer" not in markdown
    capsys.readouterr()
    assert (
        main(["study", "--domain", "museum_guide", "--readings", "aware", "--out", str(tmp_path / "x")]) == 2
    )
    assert "'aware' cannot run on 'museum_guide'" in capsys.readouterr().err
