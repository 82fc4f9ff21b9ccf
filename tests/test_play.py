"""`hmarl play`: a person (scripted here) plays with a trained robot through standard input and output."""

from __future__ import annotations

import hashlib
import io
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from hmarl.cli import main
from hmarl.paths import CONFIGS, ROOT, SHIPPED_POLICY
from hmarl.play.session import TRANSCRIPT_FIELDS
from hmarl.runs.evaluation import load_run
from hmarl.sim.config import load_sim_config
from tests.person_script import ScriptedPerson, Stdin
from tests.sims import quiz_of

EXPERIMENTS = CONFIGS / "experiments"


def play(arguments: list[str], monkeypatch: pytest.MonkeyPatch, *, limit: int = 400) -> tuple[int, str]:
    """`hmarl play ARGUMENTS` with the scripted person at standard input; the exit code and the screen."""
    screen = io.StringIO()
    monkeypatch.setattr(sys, "stdout", screen)
    monkeypatch.setattr(sys, "stdin", Stdin(ScriptedPerson(screen, limit=limit)))
    code = main(["play", *arguments])
    monkeypatch.undo()
    return code, screen.getvalue()


def read_transcript(path: Path) -> list[dict[str, Any]]:
    lines = [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines()]
    for line in lines:
        assert tuple(line) == TRANSCRIPT_FIELDS
    return lines


def digest(directory: Path) -> dict[str, str]:
    return {
        str(p.relative_to(directory)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(directory.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def small_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tabular Quiz run of 300 episodes (a second or so)."""
    run = tmp_path_factory.mktemp("runs") / "tabular"
    config = str(EXPERIMENTS / "quiz_joint_tabular.yaml")
    assert main(["train", config, "--episodes", "300", "--seed", "0", "--out", str(run)]) == 0
    return run


def test_a_scripted_person_plays_a_whole_game_with_a_role_switch(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    before = digest(SHIPPED_POLICY)
    transcript = tmp_path / "play.jsonl"
    code, screen = play(["--transcript", str(transcript), "--seed", "0"], monkeypatch)
    assert code == 0, screen
    turns = read_transcript(transcript)
    acts = [t["robot_act"] for t in turns]
    assert acts[0] == "Salutation(Greeting)" and acts[-1] == "Salutation(Closing)"
    transitions = [name for t in turns for name in t["transitions"]]
    assert "switch_to_user_asks" in transitions and "stop_playing" in transitions
    parsed = {t["parsed_act"] for t in turns}
    assert {"name", "robot_asks", "answer_correct", "switch_role", "question_with_answers", "stop"} <= parsed
    assert turns[0]["utterance"] == "Hi, my name is NAO, what is your name?"
    assert any(t["utterance"] == "Nice to meet you Charles." for t in turns)
    asked = next(t for t in turns if str(t["utterance"]).startswith("The question is:"))
    bank = quiz_of(load_sim_config(CONFIGS / "sim" / "quiz_users.yaml")).questions
    assert any(str(asked["utterance"]).startswith(f"The question is: {q.question}") for q in bank), asked
    assert [t["turn"] for t in turns] == list(range(1, len(turns) + 1))
    assert sum(t["reward"] for t in turns) == pytest.approx(
        float(screen.rsplit("reward ", 1)[1].split(";")[0])
    )
    assert "dialogue 1 over" in screen and "Traceback" not in screen
    assert digest(SHIPPED_POLICY) == before


GARBAGE = [
    b"",
    b"   ",
    b"\x00\x01\x02\x1b[31mred\x1b[0m\x7f",
    b"\xff\xfe\xfd\xc3\x28 not utf-8",
    b"x" * 100_000,
    "\u202e\u200b\ufeff emoji \U0001f916 ".encode(),
    b"\t\t\t",
    b"???",
    b"1234567890",
    b"; DROP TABLE users; --",
]


def test_garbage_at_every_prompt_never_crashes_nor_sticks(tmp_path: Path) -> None:
    """Through a real process's standard input: each reply is asked for a bounded number of times, so the
    dialogue moves on (here to the step cap), the session ends by itself, and every line was a valid turn."""
    transcript = tmp_path / "garbage.jsonl"
    lines = [GARBAGE[n % len(GARBAGE)] for n in range(2400)]
    done = subprocess.run(
        [sys.executable, "-m", "hmarl", "play", "--transcript", str(transcript), "--seed", "3"],
        input=b"\n".join(lines) + b"\n",
        capture_output=True,
        cwd=ROOT,
        timeout=300,
        check=False,
    )
    out, err = done.stdout.decode(), done.stderr.decode()
    assert done.returncode == 0, err
    assert "Traceback" not in out + err
    turns = read_transcript(transcript)
    assert "dialogue 1 over" in out
    assert len(turns) >= 100  # at most 6 lines are read per exchange
    assert all(len(str(t["person_text"])) <= 300 for t in turns)
    assert any(t["attempts"] == 3 and t["parsed_act"] == "ack" for t in turns)


def test_end_of_input_in_the_middle_ends_cleanly(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    transcript = tmp_path / "short.jsonl"
    code, screen = play(["--transcript", str(transcript), "--seed", "1"], monkeypatch, limit=7)
    assert code == 0
    assert len(read_transcript(transcript)) == 3  # two lines per exchange; the fourth was cut by the end
    assert "transcript:" in screen


@pytest.mark.parametrize("explore", [[], ["--explore"]])
def test_learn_updates_the_table_into_a_new_run_and_leaves_the_loaded_one_alone(
    explore: list[str], small_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    before = digest(small_run)
    saved = tmp_path / "online"
    code, screen = play(
        [
            str(small_run),
            "--learn",
            *explore,
            "--save",
            str(saved),
            "--transcript",
            str(tmp_path / "t.jsonl"),
        ],
        monkeypatch,
    )
    assert code == 0, screen
    assert digest(small_run) == before
    loaded = load_run(small_run).learner
    learnt = load_run(saved).learner
    old, new = loaded.state_dict()["subtasks"], learnt.state_dict()["subtasks"]
    assert [old[name]["q"] != new[name]["q"] for name in old].count(True) >= 3  # root and its games
    assert json.loads((saved / "run.json").read_text())["learnt_online"]["dialogues"] == 1
    assert main(["evaluate", str(saved), "--episodes", "3"]) == 0


def test_learn_works_for_the_neural_learner(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import torch

    monkeypatch.chdir(tmp_path)
    run = tmp_path / "neural"
    config = str(EXPERIMENTS / "quiz_joint_neural.yaml")
    starts = ["--set", "agent.neural.learning_starts=8", "--set", "agent.neural.batch_size=8"]
    assert main(["train", config, *starts, "--episodes", "3", "--seed", "0", "--out", str(run)]) == 0
    before = digest(run)
    code, _ = play([str(run), "--learn", "--save", str(tmp_path / "online")], monkeypatch)
    assert code == 0
    assert digest(run) == before
    old = torch.load(run / "weights.pt", weights_only=True)
    new = torch.load(tmp_path / "online" / "weights.pt", weights_only=True)
    changed = [
        name
        for name, part in old["subtasks"].items()
        if any(not torch.equal(w, new["subtasks"][name]["network"][k]) for k, w in part["network"].items())
    ]
    assert changed
    transcripts = list(
        (tmp_path / "runs").glob("neural-play-*.jsonl")
    )  # by default, in runs/ of the directory
    assert len(transcripts) == 1 and read_transcript(transcripts[0])


def test_ctrl_c_ends_the_session_and_saves_what_was_learnt(
    small_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    screen = io.StringIO()

    class Interrupting(ScriptedPerson):
        def _next(self) -> str:
            if len(self.lines) == 9:
                raise KeyboardInterrupt
            return super()._next()

    monkeypatch.setattr(sys, "stdout", screen)
    monkeypatch.setattr(sys, "stdin", Stdin(Interrupting(screen)))
    saved = tmp_path / "online"
    code = main(
        ["play", str(small_run), "--learn", "--save", str(saved), "--transcript", str(tmp_path / "t.jsonl")]
    )
    monkeypatch.undo()
    assert code == 130
    assert (saved / "qtables.json").is_file()
    assert "Traceback" not in screen.getvalue()
    assert len(read_transcript(tmp_path / "t.jsonl")) == 4


def test_bad_inputs_are_one_line_errors(
    small_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    existing = tmp_path / "existing.jsonl"
    existing.write_text("keep me\n")
    cases = [
        ([str(tmp_path / "nowhere")], "does not exist"),
        ([str(small_run), "--transcript", str(existing)], "exists already"),
        ([str(small_run), "--save", str(tmp_path / "s")], "only with --learn"),
        ([str(small_run), "--explore"], "only with --learn"),
        (
            [str(small_run), "--learn", "--save", str(small_run), "--transcript", str(tmp_path / "a.jsonl")],
            "already holds a run",
        ),
        ([str(small_run), "--seed", "-1"], "at least 0"),
    ]
    for arguments, message in cases:
        assert main(["play", *arguments]) == 2, arguments
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1, err
    assert existing.read_text() == "keep me\n"
    assert not (tmp_path / "a.jsonl").exists()
    taxi = tmp_path / "taxi"
    assert main(["train", str(EXPERIMENTS / "taxi_tabular.yaml"), "--episodes", "2", "--out", str(taxi)]) == 0
    capsys.readouterr()
    assert main(["play", str(taxi), "--transcript", str(tmp_path / "b.jsonl")]) == 2
    assert "dialogue domain" in capsys.readouterr().err


def test_the_shipped_policy_evaluates_without_arguments(capsys: pytest.CaptureFixture[str]) -> None:
    """`hmarl evaluate` with no run reads checkpoints/quiz_joint: a trained policy, far above a random robot's
    reward (measured: 37.4 over 300 dialogues; the random robot of `hmarl simulate` scored -9 to -527 on seeds
    0-4 and 7)."""
    assert main(["evaluate", "--episodes", "50", "--json"]) == 0
    evaluation = json.loads(capsys.readouterr().out)
    assert evaluation["episodes"] == 50
    assert evaluation["mean_reward"] > 20


@pytest.mark.parametrize("experiment", ["quiz_handcoded.yaml", "quiz_verbal_only.yaml"])
def test_a_baselines_robot_keeps_its_gestures_in_play(
    experiment: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The run's gesture restriction holds with a person as with the simulator: each verbal action comes with
    the hand-coded gesture (where the constraints allow it, else none), or with none at all for verbal-only.
    """
    import yaml

    run = tmp_path / "baseline"
    assert main(["train", str(EXPERIMENTS / experiment), "--episodes", "200", "--out", str(run)]) == 0
    transcript = tmp_path / "t.jsonl"
    code, _ = play([str(run), "--transcript", str(transcript), "--seed", "2"], monkeypatch)
    assert code == 0
    turns = read_transcript(transcript)
    assert len(turns) > 5
    if experiment == "quiz_verbal_only.yaml":
        assert {t["gesture"] for t in turns} == {"None"}
    else:
        mapping = yaml.safe_load((CONFIGS / "baselines" / "quiz_handcoded_gestures.yaml").read_text())[
            "gestures"
        ]
        assert all(t["gesture"] in (mapping[t["robot_act"]], "None") for t in turns)
        assert sum(t["gesture"] == mapping[t["robot_act"]] for t in turns) > len(turns) / 2


def test_learning_from_a_checkpoint_file_saves_under_runs_of_the_current_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Named after the checkpoint's run, in `runs/` of the current directory: never into the run, nor into the
    package when the run is the one that ships."""
    monkeypatch.chdir(tmp_path)
    run = tmp_path / "elsewhere" / "tabular"
    config = str(EXPERIMENTS / "quiz_joint_tabular.yaml")
    assert (
        main(["train", config, "--episodes", "100", "--set", "train.checkpoint_every=50", "--out", str(run)])
        == 0
    )
    checkpoint = sorted((run / "checkpoints").iterdir())[0]
    before = digest(run)
    code, _ = play(
        [str(checkpoint), "--learn", "--transcript", str(tmp_path / "t.jsonl")], monkeypatch, limit=30
    )
    assert code == 0
    assert digest(run) == before
    (saved,) = (tmp_path / "runs").glob("tabular-online-*")
    assert (saved / "qtables.json").is_file()
    assert main(["evaluate", str(saved), "--episodes", "2"]) == 0
