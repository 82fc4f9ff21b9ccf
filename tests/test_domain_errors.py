"""Every kind of mistake in a domain file is one clear `DomainError` naming the file, the key and the
value."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

from hmarl.cli import main
from hmarl.domain.analysis import analyse
from hmarl.domain.loader import load_domain, parse_domain, read_document
from hmarl.errors import DomainError
from hmarl.paths import QUIZ_DOMAIN, QUIZ_USERS
from tests.tiny import tiny, write


def error_for(tmp_path: Path, document: dict[str, Any] | str) -> DomainError:
    path = write(tmp_path, document)
    with pytest.raises(DomainError) as caught:
        load_domain(path)
    error = caught.value
    assert error.file == str(path)
    assert str(path) in str(error)
    return error


def test_the_tiny_domain_is_valid_and_counted_by_hand(tmp_path: Path) -> None:
    stats = analyse(load_domain(write(tmp_path, tiny())))
    # Step x Flag = 6 states, times 2 verbal x 2 non-verbal actions.
    assert stats.propositional_state_actions == 6 * 2 * 2
    # root: (start) -> the leaf child, (middle) -> Finish with no gesture; leaf: (start, off) -> Go x {Wave,
    # None}.
    assert stats.per_subtask == {"M(0,0) root": (2, 2), "M(1,0) leaf": (1, 2)}
    assert stats.constrained_state_actions == 4


def test_unknown_variable(tmp_path: Path) -> None:
    document = tiny()
    document["subtasks"]["root"]["constraints"][0]["when"] = {"Stage": "start"}
    error = error_for(tmp_path, document)
    assert error.key == "subtasks.root.constraints[0].when.Stage"
    assert "unknown variable 'Stage'" in error.message


def test_unknown_value(tmp_path: Path) -> None:
    document = tiny()
    document["verbal_actions"]["Go"]["effects"] = {"Step": "sideways"}
    error = error_for(tmp_path, document)
    assert error.key == "verbal_actions.Go.effects.Step"
    assert "'sideways'" in error.message


def test_unknown_action(tmp_path: Path) -> None:
    document = tiny()
    document["subtasks"]["leaf"]["verbal"] = ["Go", "Jump"]
    error = error_for(tmp_path, document)
    assert error.key == "subtasks.leaf.verbal"
    assert "'Jump'" in error.message


def test_unknown_gesture(tmp_path: Path) -> None:
    document = tiny()
    document["subtasks"]["leaf"]["constraints"][0]["nonverbal"] = ["Wave", "Bow"]
    error = error_for(tmp_path, document)
    assert error.key == "subtasks.leaf.constraints[0].nonverbal"
    assert "'Bow'" in error.message


def test_unknown_subtask(tmp_path: Path) -> None:
    document = tiny()
    document["subtasks"]["root"]["children"] = ["leaf", "ghost"]
    error = error_for(tmp_path, document)
    assert error.key == "subtasks.root.children"
    assert "'ghost'" in error.message


def test_duplicate_name(tmp_path: Path) -> None:
    text = yaml.safe_dump(tiny(), sort_keys=False).replace(
        "\nverbal_actions:\n", "\nverbal_actions:\n  Go:\n    say: Again.\n", 1
    )
    error = error_for(tmp_path, text)
    assert error.key.startswith("line ")
    assert "duplicate name 'Go'" in error.message


def test_duplicate_subtask_id(tmp_path: Path) -> None:
    document = tiny()
    document["subtasks"]["leaf"]["id"] = [0, 0]
    error = error_for(tmp_path, document)
    assert error.key == "subtasks.leaf.id"
    assert "duplicate id [0, 0]" in error.message


def test_cycle_of_children(tmp_path: Path) -> None:
    document = tiny()
    document["subtasks"]["leaf"]["children"] = ["root"]
    error = error_for(tmp_path, document)
    assert error.key == "subtasks.leaf.children"
    assert "root -> leaf -> root" in error.message


def test_malformed_condition(tmp_path: Path) -> None:
    document = tiny()
    document["subtasks"]["root"]["terminal"] = "Step == done"
    error = error_for(tmp_path, document)
    assert error.key == "subtasks.root.terminal"
    assert "'Step == done'" in error.message


def test_condition_on_a_variable_the_subtask_does_not_see(tmp_path: Path) -> None:
    document = tiny()
    document["subtasks"]["root"]["constraints"][1]["when"] = {"Step": "middle", "Flag": "off"}
    error = error_for(tmp_path, document)
    assert error.key == "subtasks.root.constraints[1].when.Flag"


def test_rule_that_matches_nothing(tmp_path: Path) -> None:
    document = tiny()
    document["subtasks"]["leaf"]["constraints"].append({"when": {"Flag": "on"}, "verbal": ["Go"]})
    error = error_for(tmp_path, document)
    assert error.key == "subtasks.leaf.constraints[1].when"
    assert "matches no reachable state" in error.message
    assert "Flag=on" in error.message


def test_reachable_state_with_no_allowed_action(tmp_path: Path) -> None:
    document = tiny()
    del document["subtasks"]["root"]["constraints"][1]
    error = error_for(tmp_path, document)
    assert error.key == "subtasks.root.constraints"
    assert "{Step: middle}" in error.message


def test_child_allowed_where_it_has_ended(tmp_path: Path) -> None:
    document = tiny()
    document["subtasks"]["root"]["constraints"][1]["children"] = ["leaf"]
    error = error_for(tmp_path, document)
    assert "'leaf' is allowed where it has already ended" in error.message


def test_not_yaml(tmp_path: Path) -> None:
    error = error_for(tmp_path, "domain: [tiny\nvariables: {")
    assert "not valid YAML" in error.message


def test_not_a_mapping(tmp_path: Path) -> None:
    error = error_for(tmp_path, "- just\n- a list\n")
    assert error.key == "<document>"


def test_unknown_key(tmp_path: Path) -> None:
    document = tiny()
    document["subtasks"]["leaf"]["termnal"] = {"Step": "middle"}
    error = error_for(tmp_path, document)
    assert error.key == "subtasks.leaf.termnal"


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(DomainError, match="cannot be read"):
        load_domain(tmp_path / "absent.yaml")


def test_command_line_prints_one_line_and_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    document = tiny()
    document["subtasks"]["root"]["children"] = ["ghost"]
    path = write(tmp_path, document)
    assert main(["domain", "stats", str(path)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1
    assert str(path) in lines[0] and "subtasks.root.children" in lines[0] and "'ghost'" in lines[0]
    assert "Traceback" not in captured.err
    assert captured.out == ""


def test_a_domain_file_reports_all_its_mistakes_in_one_run(tmp_path: Path) -> None:
    """Mistakes in six places, two of them constraints of one subtask: each section is read on its own, and
    one that names what another section declares is read once that section is right (its errors would repeat).
    """
    document = tiny()
    document["variables"]["Mood"] = {"values": ["calm"], "initial": "angry"}
    document["verbal_actions"]["Go"]["effects"] = {"Step": "sideways"}
    document["nonverbal_groups"] = {"waves": ["Wave", "Bow"]}
    document["reward"]["terminl"] = 10
    leaf = document["subtasks"]["leaf"]
    leaf["constraints"] += [
        {"when": {"Step": "middle"}, "verbal": ["Jump"]},
        {"when": {"Stage": "x"}, "verbal": ["Go"]},
    ]
    error = error_for(tmp_path, document)
    # The actions, the reward and the subtasks name variables: they wait for the variables to be right.
    assert [each.key for each in error.every()] == ["variables.Mood.initial", "nonverbal_groups.waves"]
    # With the variables right, the sections that read them are read too.
    document["variables"]["Mood"] = ["calm"]
    error = error_for(tmp_path, document)
    assert [each.key for each in error.every()] == [
        "nonverbal_groups.waves",
        "verbal_actions.Go.effects.Step",
        "reward.terminl",
    ]
    # With the actions and groups right, the subtasks are read: each constraint's mistake.
    document["verbal_actions"]["Go"]["effects"] = {"Step": "middle"}
    document["nonverbal_groups"] = {"waves": ["Wave"]}
    error = error_for(tmp_path, document)
    assert [each.key for each in error.every()] == [
        "reward.terminl",
        "subtasks.leaf.constraints[1].verbal",
        "subtasks.leaf.constraints[2].when.Stage",
    ]
    assert all(each.file == error.file for each in error.every())


@pytest.mark.slow
def test_domain_check_says_what_it_checked_and_reports_every_mistake(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["domain", "check", str(QUIZ_DOMAIN), "--sim", str(QUIZ_USERS)]) == 0
    printed = capsys.readouterr().out
    assert "domain 'quiz' is valid: 21 variables, 80 verbal and 20 non-verbal actions, 5 subtasks" in printed
    assert (
        "reachable states; every constraint matches" in printed and "simulator is valid for 'quiz'" in printed
    )
    document = tiny()
    document["subtasks"]["root"]["children"] = ["ghost"]
    assert main(["domain", "check", str(write(tmp_path, document))]) == 2
    assert "'ghost'" in capsys.readouterr().err
    sim = yaml.safe_load(QUIZ_USERS.read_text())
    sim["domain"] = str(QUIZ_USERS.parent / sim["domain"])
    sim["quiz"]["questions"] = str(QUIZ_USERS.parent / sim["quiz"]["questions"])
    sim["users"]["intuitive_gestures"] = str(QUIZ_USERS.parent / sim["users"]["intuitive_gestures"])
    sim["recognition"]["speech_error"] = 1.5
    sim["users"]["conformity"] = [0.9, 0.5]
    broken = tmp_path / "users.yaml"
    broken.write_text(yaml.safe_dump(sim))
    assert main(["domain", "check", str(QUIZ_DOMAIN), "--sim", str(broken)]) == 2
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("hmarl: error:")]
    assert len(lines) == 2 and all(str(broken) in line for line in lines)


@pytest.mark.slow
def test_domain_stats_says_how_far_a_long_search_is() -> None:
    """The Quiz's search is told how far it is every 10,000 states; the command shows it (here at once, not
    after a second)."""
    calls: list[tuple[int, int]] = []
    fresh = parse_domain(read_document(QUIZ_DOMAIN)[0], file=str(QUIZ_DOMAIN))  # searched by no one yet
    analyse(fresh, progress=lambda *now: calls.append(now))
    assert len(calls) >= 10  # 12 for the Quiz today
    assert [visited for visited, _ in calls] == [10_000 * n for n in range(1, len(calls) + 1)]
    # In a process of its own (this one has searched the Quiz already), with status lines at once.
    done = subprocess.run(
        [sys.executable, "-m", "hmarl", "domain", "stats", str(QUIZ_DOMAIN)],
        capture_output=True,
        text=True,
        env={**os.environ, "HMARL_STATUS_SECONDS": "0"},
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    shown = done.stderr.splitlines()
    assert len(shown) == len(calls)
    assert shown[-1].startswith(
        f"hmarl domain stats: searching the reachable states: {calls[-1][0]:,} visited"
    )
