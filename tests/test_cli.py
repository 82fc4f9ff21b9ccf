"""The command line as a user meets it: overrides, TensorBoard, progress, help, and every bad input a one-line
error.

Each bad input must end with exit code 2, one line on stderr naming what is wrong, no traceback, and nothing
overwritten.
"""

from __future__ import annotations

import json
import re
import selectors
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from hmarl import __version__
from hmarl.cli import main
from hmarl.paths import CONFIGS

EXPERIMENTS = CONFIGS / "experiments"
TABULAR = EXPERIMENTS / "quiz_joint_tabular.yaml"
TAXI = EXPERIMENTS / "taxi_tabular.yaml"


def one_line_error(capsys: pytest.CaptureFixture[str], *args: str, naming: str) -> str:
    assert main(list(args)) == 2
    error = capsys.readouterr().err
    assert len(error.strip().splitlines()) == 1, error
    assert "Traceback" not in error and naming in error, error
    return error


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cli") / "run"
    assert (
        main(
            [
                "train",
                str(TABULAR),
                "--set",
                "train.episodes=60",
                "--set",
                "train.log_every=10",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    return out


def test_overrides_are_applied_checked_and_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    sets = ["--set", "agent.tabular.epsilon=0.2", "--set", "train.episodes=5", "--set", "env.max_steps=50"]
    assert main(["train", str(TABULAR), *sets, "--out", str(out)]) == 0
    written = yaml.safe_load((out / "config.yaml").read_text())
    assert written["agent"]["tabular"]["epsilon"] == 0.2 and written["train"]["episodes"] == 5
    assert written["env"]["max_steps"] == 50
    assert (out / "episodes.csv").read_text().count("\n") == 6
    # The resolved configuration runs again as it is.
    assert main(["train", str(out / "config.yaml"), "--out", str(tmp_path / "again")]) == 0
    capsys.readouterr()
    one_line_error(
        capsys, "train", str(TABULAR), "--set", "agent.tabular.epsilon=2", naming="agent.tabular.epsilon"
    )
    one_line_error(
        capsys, "train", str(TABULAR), "--set", "agent.tabular.eps=0.1", naming="agent.tabular.eps"
    )
    one_line_error(capsys, "train", str(TABULAR), "--set", "agent.kind=deep", naming="agent.kind")
    one_line_error(capsys, "train", str(TABULAR), "--set", "train.seed=abc", naming="train.seed")
    one_line_error(capsys, "train", str(TABULAR), "--set", "nonsense", naming="key=value")


def test_tensorboard_holds_the_grouped_tags(run: Path) -> None:
    events = EventAccumulator(str(run))
    events.Reload()
    scalars = set(events.Tags()["scalars"])
    for tag in (
        "episode/reward",
        "episode/length",
        "episode/epsilon",
        "episode/correct_answer",
        "episode/correct_answers",
        "episode/imitations",
        "episode/repeated_state",
        "episode/imitation_rate",
        "subtask/root/td_error",
        "subtask/root/updates_per_second",
        "subtask/root/q",
        "subtask/root/updates",
        "subtask/ask_question/td_error",
        "perf/episodes_per_second",
        "perf/updates_per_second",
    ):
        assert tag in scalars, tag
    # A 60-episode run has fewer episodes than a curve's 100 points: a point every episode.
    assert [event.step for event in events.Scalars("episode/reward")] == list(range(1, 61))
    assert "config/text_summary" in events.Tags()["tensors"]


def test_neural_runs_log_their_loss(tmp_path: Path) -> None:
    out = tmp_path / "run"
    sets = [
        "train.episodes=12",
        "train.log_every=4",
        "agent.neural.learning_starts=32",
        "agent.neural.batch_size=8",
    ]
    args = [part for setting in sets for part in ("--set", setting)]
    assert main(["train", str(EXPERIMENTS / "taxi_neural.yaml"), *args, "--out", str(out)]) == 0
    events = EventAccumulator(str(out))
    events.Reload()
    assert (
        "subtask/navigate_R/loss" in events.Tags()["scalars"]
        or "subtask/navigate_G/loss" in events.Tags()["scalars"]
    )


def test_an_existing_run_is_never_overwritten(run: Path, capsys: pytest.CaptureFixture[str]) -> None:
    before = (run / "episodes.csv").read_bytes()
    one_line_error(capsys, "train", str(TABULAR), "--out", str(run), naming="--resume")
    assert (run / "episodes.csv").read_bytes() == before


def test_out_onto_a_file_or_an_unwritable_place(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    file = tmp_path / "file"
    file.write_text("keep me")
    one_line_error(capsys, "train", str(TABULAR), "--out", str(file), naming="is a file")
    one_line_error(capsys, "train", str(TABULAR), "--out", str(file / "below"), naming="cannot be written")
    assert file.read_text() == "keep me"


@pytest.mark.parametrize(
    ("args", "naming"),
    [
        (["--episodes", "0"], "--episodes"),
        (["--episodes", "-3"], "--episodes"),
        (["--seed", "-1"], "--seed"),
        (["--episodes", "many"], "--episodes"),
    ],
)
def test_bad_training_flags(args: list[str], naming: str, capsys: pytest.CaptureFixture[str]) -> None:
    one_line_error(capsys, "train", str(TABULAR), *args, naming=naming)


def test_resume_without_a_run_or_with_other_settings(
    tmp_path: Path, run: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    one_line_error(capsys, "train", "--resume", str(tmp_path), naming="not a run directory")
    one_line_error(capsys, "train", str(TABULAR), "--resume", str(run), naming="--resume")


def corrupt_table(run: Path, destination: Path, change: str) -> Path:
    """A copy of the run whose saved Q-table has one thing wrong."""
    destination.mkdir()
    for name in ("run.json", "config.yaml"):
        (destination / name).write_text((run / name).read_text())
    table = json.loads((run / "qtables.json").read_text())
    row = table["subtasks"]["root"]["q"][0]
    if change == "nan":
        row[3] = float("nan")
    elif change == "infinity":
        row[3] = float("inf")
    elif change == "string":
        row[3] = "high"
    elif change == "shape":
        row[0] = row[0][:-1]
    elif change == "slot":
        row[1] = 999
    (destination / "qtables.json").write_text(json.dumps(table))
    return destination


@pytest.mark.parametrize("change", ["nan", "infinity", "string", "shape", "slot"])
def test_evaluate_refuses_a_broken_table(
    change: str, run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    broken = corrupt_table(run, tmp_path / "broken", change)
    one_line_error(capsys, "evaluate", str(broken), "--episodes", "3", naming="root")


def test_evaluate_refuses_a_table_of_another_run(
    run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    verbal = tmp_path / "verbal"
    assert (
        main(["train", str(EXPERIMENTS / "quiz_verbal_only.yaml"), "--episodes", "5", "--out", str(verbal)])
        == 0
    )
    (verbal / "qtables.json").write_text(
        (run / "qtables.json").read_text()
    )  # a joint table under verbal-only
    one_line_error(
        capsys, "evaluate", str(verbal), "--episodes", "3", naming="nonverbal 'joint', not 'verbal_only'"
    )
    taxi = tmp_path / "taxi"
    assert main(["train", str(TAXI), "--episodes", "5", "--out", str(taxi)]) == 0
    (verbal / "qtables.json").write_text((taxi / "qtables.json").read_text())  # a Taxi table under the Quiz
    one_line_error(capsys, "evaluate", str(verbal), "--episodes", "3", naming="taxi")


def test_evaluate_with_no_episodes_or_one(run: Path, capsys: pytest.CaptureFixture[str]) -> None:
    one_line_error(capsys, "evaluate", str(run), "--episodes", "0", naming="--episodes")
    one_line_error(capsys, "evaluate", str(run), "--episodes", "0", "--json", naming="--episodes")
    assert main(["evaluate", str(run), "--episodes", "1", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)  # valid JSON: no NaN
    assert printed["ci95"] is None and printed["episodes"] == 1


def test_evaluate_a_checkpoint_file(run: Path, capsys: pytest.CaptureFixture[str]) -> None:
    checkpoint = sorted((run / "checkpoints").glob("episode-*"))[-1]
    assert main(["evaluate", str(checkpoint), "--episodes", "5", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["episodes"] == 5
    truncated = checkpoint.with_name("episode-99999999.json")
    truncated.write_bytes(checkpoint.read_bytes()[:100])
    try:
        one_line_error(capsys, "evaluate", str(truncated), naming="truncated or corrupt")
    finally:
        truncated.unlink()


@pytest.mark.parametrize(
    ("args", "naming"),
    [
        (["compare", str(TABULAR), "--seeds", "0"], "--seeds"),
        (["compare", str(TABULAR), str(TABULAR), "--seeds", "1"], "twice"),
        (["compare", str(TABULAR), "--window", "0"], "--window"),
        (["simulate", "--max-steps", "0"], "--max-steps"),
        (["simulate", "--domain", str(CONFIGS / "domains" / "taxi.yaml")], "user simulator"),
    ],
)
def test_bad_inputs_to_other_commands(
    args: list[str], naming: str, capsys: pytest.CaptureFixture[str]
) -> None:
    one_line_error(capsys, *args, naming=naming)


def test_compare_with_one_seed_reads_as_english(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = [
        "compare",
        str(TAXI),
        "--seeds",
        "1",
        "--episodes",
        "3",
        "--workers",
        "1",
        "--out",
        str(tmp_path / "c"),
    ]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "1 seed " in printed and "nan" not in printed and "1 seeds" not in printed


def test_module_entry_point_version_help_and_a_quiet_progress_bar(tmp_path: Path) -> None:
    version = subprocess.run([sys.executable, "-m", "hmarl", "--version"], capture_output=True, text=True)
    assert version.returncode == 0 and version.stdout.strip() == f"hmarl {__version__}"
    helped = subprocess.run(
        [sys.executable, "-m", "hmarl", "train", "--help"], capture_output=True, text=True
    )
    assert "--resume" in helped.stdout and "(default: 10000)" not in helped.stdout
    assert "Ctrl-C" in helped.stdout and "runs/{experiment}" in helped.stdout
    trained = subprocess.run(
        [sys.executable, "-m", "hmarl", "train", str(TAXI), "--episodes", "30", "--out", str(tmp_path / "r")],
        capture_output=True,
        text=True,
    )
    assert trained.returncode == 0
    assert trained.stderr == ""  # stderr is not a terminal: no progress bar, and nothing else


@pytest.mark.parametrize("script", ["train_tabular.py", "train_neural.py"])
def test_the_one_page_training_scripts_run(script: str, tmp_path: Path) -> None:
    path = Path(__file__).parent.parent / "scripts" / script
    done = subprocess.run(
        [
            sys.executable,
            str(path),
            "--episodes",
            "20",
            "--seed",
            "3",
            "--log-every",
            "5",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    (run,) = tmp_path.iterdir()
    assert any(p.name.startswith("events.out.tfevents.") for p in run.iterdir())
    if "neural" in script:
        assert (run / "weights.pt").is_file()


def test_run_files_are_ordinary_and_their_paths_relative(run: Path) -> None:
    import os
    import stat

    umask = os.umask(0)
    os.umask(umask)
    for name in ("run.json", "config.yaml", "qtables.json"):
        assert stat.S_IMODE((run / name).stat().st_mode) == 0o666 & ~umask, name
    saved = json.loads((run / "run.json").read_text())
    assert not saved["config"]["env"]["domain"].startswith("/")
    assert (run / saved["config"]["env"]["domain"]).resolve() == (CONFIGS / "domains" / "quiz.yaml").resolve()


def test_default_run_directories_differ_within_a_second(tmp_path: Path) -> None:
    from hmarl.runs.directory import default_directory

    made = {default_directory("x", "tabular", 0, root=tmp_path) for _ in range(3)}
    assert len(made) == 3


def test_resume_refuses_a_damaged_or_foreign_checkpoint(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    sets = ["--set", "train.episodes=40", "--set", "train.checkpoint_every=10"]
    assert main(["train", str(TABULAR), *sets, "--out", str(out)]) == 0
    rows = (out / "episodes.csv").read_bytes()
    newest = sorted((out / "checkpoints").glob("episode-*.json"))[-1]
    saved = newest.read_bytes()
    newest.write_bytes(saved[: len(saved) // 2])
    one_line_error(capsys, "train", "--resume", str(out), "--episodes", "50", naming="truncated or corrupt")
    older = json.loads(saved)
    older["format"] = 0
    newest.write_text(json.dumps(older))
    one_line_error(capsys, "train", "--resume", str(out), "--episodes", "50", naming="format")
    foreign = json.loads(saved)
    foreign["learner"]["domain"] = "taxi"
    newest.write_text(json.dumps(foreign))
    one_line_error(capsys, "train", "--resume", str(out), "--episodes", "50", naming="taxi")
    assert (out / "episodes.csv").read_bytes() == rows  # nothing was written over


@pytest.mark.slow
def test_a_long_command_off_a_terminal_prints_status_lines(tmp_path: Path) -> None:
    """stderr to a pipe (`| tee log`, CI, nohup): no bar, but a plain status line within 30 s."""
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "hmarl",
            "train",
            str(TABULAR),
            "--episodes",
            "1000000",
            "--out",
            str(tmp_path / "r"),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert process.stderr is not None
    started = time.monotonic()
    try:
        with selectors.DefaultSelector() as selector:
            selector.register(process.stderr, selectors.EVENT_READ)
            assert selector.select(timeout=30), "no status line within 30 s"
            line = process.stderr.readline()
    finally:
        process.send_signal(signal.SIGINT)
        process.wait(timeout=60)
    assert time.monotonic() - started < 31
    assert re.fullmatch(
        r"train quiz_joint_tabular: \d+/1000000 episodes \(\d+ %\), [\d.]+ episodes/s, about .+ left, "
        r"mean reward of the last 100 -?[\d.]+\n",
        line,
    ), line
    assert "\r" not in line and "it/s" not in line, "a progress bar's output, not a line"


def test_a_comparison_in_one_process_reports_its_progress(tmp_path: Path) -> None:
    from hmarl.experiments.compare import compare
    from hmarl.runs.config import load_experiment

    reported: list[int] = []
    config = load_experiment(TABULAR)
    compare([config], seeds=[0, 1], episodes=100, out=tmp_path / "c", workers=1, progress=reported.append)
    assert reported == [20] * 10  # every 20 episodes of each of the two runs (it used to report nothing)
