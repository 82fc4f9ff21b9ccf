"""`hmarl reproduce` at tiny settings writes a real PNG and results files with every field; `simulate
--policy`."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.image
import pytest

from hmarl.cli import main
from hmarl.paths import CONFIGS
from tests.test_study import kill_after_checkpoints


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("reproduce") / "out"
    assert main(["reproduce", "--episodes", "40", "--seeds", "3", "--workers", "2", "--out", str(out)]) == 0
    return out


def test_figure_2_is_a_png(reproduced: Path) -> None:
    path = reproduced / "figure2.png"
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    height, width, _ = matplotlib.image.imread(path).shape
    assert width >= 800 and height >= 500


def test_results_hold_every_field(reproduced: Path) -> None:
    results = json.loads((reproduced / "results.json").read_text())
    assert set(results["learners"]) == {"joint", "verbal_only", "handcoded"}
    for learner in results["learners"].values():
        assert isinstance(learner["mean_last_1000"], float) and isinstance(learner["ci95"], float)
        assert len(learner["seeds"]) == 3
        assert set(learner["components"]) == {"correct_answer", "terminal", "repeated_state", "imitation"}
        shares = [part["share"] for part in learner["components"].values()]
        assert abs(sum(shares) - 1.0) < 1e-9 or sum(shares) == 0
    assert results["learners"]["verbal_only"]["components"]["imitation"]["mean"] == 0.0
    for gain in ("gain_vs_verbal_only", "gain_vs_handcoded"):
        assert {"value", "ci95"} <= set(results[gain])
        low, high = results[gain]["interval"]
        assert low <= high and results[gain]["ci95"] == pytest.approx((high - low) / 2)
    assert results["gain_vs_verbal_only"]["paper"] == 27 and results["gain_vs_handcoded"]["paper"] == 8
    assert results["episodes"] == 40 and results["wall_seconds"] > 0
    table = (reproduced / "results.md").read_text()
    assert "| joint |" in table and "+27 %" in table and "+8 %" in table
    for learner in ("joint", "verbal_only", "handcoded"):
        runs = list((reproduced / "runs").glob("quiz_*__tabular__*"))
        assert any((run / "checkpoints").is_dir() for run in runs), learner
        assert any(any(run.glob("events.out.tfevents.*")) for run in runs)


def test_the_neural_and_the_tabular_figure_2_in_one_run(reproduced: Path, tmp_path: Path) -> None:
    out = tmp_path / "both"
    args = ["reproduce", "--learner", "both", "--episodes", "40", "--seeds", "3", "--workers", "2"]
    assert main([*args, "--out", str(out)]) == 0
    results = json.loads((out / "results.json").read_text())
    assert results["learner"] == "both" and results["seeds"] == 3
    tabular = json.loads((reproduced / "results.json").read_text())
    for name, learner in results["tabular"]["learners"].items():  # the same runs as a tabular reproduction's
        assert learner["seeds"] == tabular["learners"][name]["seeds"]
    neural = results["neural"]
    assert {learner["experiment"] for learner in neural["learners"].values()} == {
        "quiz_joint_neural",
        "quiz_verbal_only_neural",
        "quiz_handcoded_neural",
    }
    assert neural["learners"]["verbal_only"]["components"]["imitation"]["mean"] == 0.0
    assert {"value", "ci95", "interval", "paper"} <= set(neural["gain_vs_handcoded"])
    for run in (
        f"quiz_{name}_neural__neural__{seed}" for name in ("joint", "handcoded") for seed in range(3)
    ):
        assert (out / "runs" / run / "weights.pt").is_file()
    table = (out / "results.md").read_text()
    assert "## The tabular learners" in table and "## The neural learners" in table
    assert "factored network" in table
    assert (out / "figure2.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_reproduce_refuses_no_seeds(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["reproduce", "--seeds", "0", "--out", str(tmp_path / "x")]) == 2
    assert "--seeds" in capsys.readouterr().err


def test_simulate_plays_a_trained_policy_with_its_gestures(
    reproduced: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    handcoded = reproduced / "runs" / "quiz_handcoded__tabular__0"
    assert main(["simulate", "--policy", str(handcoded), "--seed", "4"]) == 0
    printed = capsys.readouterr().out
    assert "greedy policy" in printed and "robot: Hi, my name is NAO" in printed
    assert "<Hello>" in printed.splitlines()[2]  # the hand-coded <Salutation(Greeting), Hello>
    taxi = reproduced / "taxi"
    assert (
        main(
            [
                "train",
                str(CONFIGS / "experiments" / "taxi_tabular.yaml"),
                "--episodes",
                "2",
                "--out",
                str(taxi),
            ]
        )
        == 0
    )
    capsys.readouterr()
    assert main(["simulate", "--policy", str(taxi)]) == 2
    assert "user simulator" in capsys.readouterr().err


RESUMABLE = ["--episodes", "1200", "--seeds", "2", "--workers", "2", "--checkpoint-every", "100"]


@pytest.mark.slow
def test_a_killed_reproduction_resumes_to_the_uninterrupted_one(tmp_path: Path) -> None:
    whole = tmp_path / "whole"
    assert main(["reproduce", *RESUMABLE, "--out", str(whole)]) == 0
    killed = tmp_path / "killed"
    kill_after_checkpoints(["reproduce", *RESUMABLE, "--out", str(killed)], killed, 8)
    assert not (killed / "results.json").exists(), "killed before the end"
    runs = killed / "runs"
    partial = [run for run in runs.iterdir() if not (run / "qtables.json").exists()]
    assert partial, "some run was killed before its end"
    assert main(["reproduce", "--resume", str(killed)]) == 0
    for run in sorted((whole / "runs").iterdir()):
        again = killed / "runs" / run.name
        assert (again / "episodes.csv").read_bytes() == (run / "episodes.csv").read_bytes(), run.name
    results, expected = (json.loads((d / "results.json").read_text()) for d in (killed, whole))
    results.pop("wall_seconds"), expected.pop("wall_seconds")
    assert results == expected


def test_an_existing_reproduction_is_refused_resumed_or_replaced(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    tiny = ["--episodes", "10", "--seeds", "1", "--workers", "1"]
    assert main(["reproduce", *tiny, "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["reproduce", *tiny, "--out", str(out)]) == 2
    error = capsys.readouterr().err.strip()
    assert "--resume" in error and "--force" in error and str(out) in error and len(error.splitlines()) == 1
    (out / "results.md").write_text("stale", encoding="utf-8")
    assert main(["reproduce", *tiny, "--out", str(out), "--force"]) == 0
    assert (out / "results.md").read_text(encoding="utf-8") != "stale"
    assert main(["reproduce", "--resume", str(out)]) == 0  # finished: every run kept, the files written again
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine", encoding="utf-8")
    assert main(["reproduce", *tiny, "--out", str(mine), "--force"]) == 2
    assert "not a reproduction" in capsys.readouterr().err and (mine / "notes.txt").exists()
    assert main(["reproduce", "--resume", str(mine)]) == 2
    assert "not a reproduction" in capsys.readouterr().err
