"""Runs killed at any moment (SIGKILL, also inside a checkpoint write) and resumed equal runs never stopped.

Each case trains once uninterrupted, then again with kills at random points and inside checkpoint writes, each
followed by `hmarl train --resume`; the episodes.csv files must be byte for byte the same. Ctrl-C (SIGINT)
stops at the end of an episode with a checkpoint and a resume hint, without a traceback.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hmarl.experiments.plan import groups
from hmarl.paths import CONFIGS

EXPERIMENTS = CONFIGS / "experiments"
CASES = {
    "tabular": (
        EXPERIMENTS / "quiz_joint_tabular.yaml",
        ["train.episodes=3000", "train.checkpoint_every=100", "train.keep_checkpoints=2"],
    ),
    "neural": (
        EXPERIMENTS / "quiz_joint_neural.yaml",
        [
            "train.episodes=400",
            "train.checkpoint_every=20",
            "agent.neural.learning_starts=64",
            "agent.neural.batch_size=16",
            "agent.neural.buffer_size=3000",
            "agent.neural.hidden=[16]",
        ],
    ),
}


def command(*args: str) -> list[str]:
    return [sys.executable, "-m", "hmarl", *args]


def start(config: Path, settings: list[str], out: Path) -> subprocess.Popen[bytes]:
    sets = [part for setting in settings for part in ("--set", setting)]
    return subprocess.Popen(
        command("train", str(config), *sets, "--out", str(out)),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )


def checkpoints_of(out: Path) -> list[Path]:
    folder = out / "checkpoints"
    return (
        sorted(folder.glob("episode-*.json")) + sorted(folder.glob("episode-*.pt")) if folder.is_dir() else []
    )


def wait_for_a_checkpoint(process: subprocess.Popen[bytes], out: Path, episode: int = 0) -> bool:
    """Wait until the run has written a whole checkpoint (at `episode` or later); False if it ended first."""
    while process.poll() is None:
        written = checkpoints_of(out)
        if written and int(written[-1].stem.split("-")[1]) >= episode:
            return True
        time.sleep(0.002)
    return False


def kill_inside_a_checkpoint_write(process: subprocess.Popen[bytes], out: Path) -> None:
    """SIGKILL the run the moment a checkpoint's temporary file exists (a write under way)."""
    folder = out / "checkpoints"
    while process.poll() is None:
        if any(name.endswith(".tmp") for name in os.listdir(folder)):
            process.kill()
            break
    process.wait()


def rows_written(out: Path) -> int:
    csv = out / "episodes.csv"
    return csv.read_bytes().count(b"\n") - 1 if csv.is_file() else 0


def kill_past_row(process: subprocess.Popen[bytes], out: Path, row: int) -> None:
    """SIGKILL the run once its episodes.csv holds `row` rows or more (wherever the run is by then).

    Progress, not a time measured on another run: on a loaded machine a run's speed varies too much for a
    delay to land where it was aimed.
    """
    while process.poll() is None:
        if rows_written(out) >= row:
            process.kill()
            break
        time.sleep(0.002)
    process.wait()


def resume(out: Path) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        command("train", "--resume", str(out)), stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["tabular", "neural"])
def test_killed_and_resumed_runs_equal_the_uninterrupted_run(kind: str, tmp_path: Path) -> None:
    config, settings = CASES[kind]
    reference = tmp_path / "reference"
    finished = start(config, settings, reference)
    assert finished.wait(timeout=600) == 0, finished.stderr.read() if finished.stderr else ""
    expected = (reference / "episodes.csv").read_bytes()
    rows = expected.count(b"\n") - 1
    assert rows == int(settings[0].split("=")[1])

    rng = np.random.default_rng(7)
    inside_writes = mid_run = 0
    for attempt in range(4):
        out = tmp_path / f"killed-{attempt}"
        process = start(config, settings, out)
        every = int(settings[1].split("=")[1])
        later = every * int(rng.integers(1, rows // every // 2)) if attempt % 2 == 0 else 0
        assert wait_for_a_checkpoint(process, out, later), "the run ended before the checkpoint awaited"
        if attempt % 2 == 0:
            kill_inside_a_checkpoint_write(process, out)
        else:
            kill_past_row(process, out, int(rng.integers(every + 1, rows - every)))
        inside_writes += attempt % 2 == 0 and process.returncode == -signal.SIGKILL
        if attempt == 3:  # and kill the resumed run too, then resume again
            last = rows - every // 2
            kill_past_row(resume(out), out, int(rng.integers(min(rows_written(out) + 1, last - 1), last)))
        kept = int(checkpoints_of(out)[-1].stem.split("-")[1])
        mid_run += process.returncode == -signal.SIGKILL and kept < rows
        written = (out / "episodes.csv").read_bytes().count(b"\n") - 1
        print(
            f"{kind} kill {attempt}: {written} rows on disk, resuming from the checkpoint at episode {kept}"
        )
        again = resume(out)
        assert again.wait(timeout=600) == 0, again.stderr.read() if again.stderr else ""
        assert (out / "episodes.csv").read_bytes() == expected, f"attempt {attempt}"
    assert inside_writes >= 1, "no kill landed inside a checkpoint write"
    assert mid_run >= 3, "too few kills landed between the first and the last checkpoint"


def test_ctrl_c_stops_at_an_episode_end_with_a_checkpoint_and_resumes(tmp_path: Path) -> None:
    config, settings = CASES["tabular"]
    settings = ["train.episodes=20000", "train.checkpoint_every=0"]
    out = tmp_path / "run"
    process = start(config, settings, out)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        csv = out / "episodes.csv"
        if csv.is_file() and csv.read_bytes().count(b"\n") > 200:
            break
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=120)
    assert process.returncode == 130
    assert b"Traceback" not in stderr
    assert f"hmarl train --resume {out}".encode() in stdout
    checkpoint = sorted((out / "checkpoints").glob("episode-*.json"))
    assert len(checkpoint) == 1
    done = int(checkpoint[0].stem.split("-")[1])
    assert 200 <= done < 20000
    assert (out / "episodes.csv").read_bytes().count(b"\n") == done + 1
    resumed = subprocess.run(
        command("train", "--resume", str(out), "--episodes", str(done + 50)), capture_output=True, timeout=600
    )
    assert resumed.returncode == 0
    assert (out / "episodes.csv").read_bytes().count(b"\n") == done + 51


def _interruptible() -> None:
    """In the child before it runs: SIGINT back to its default. A test suite started in the background by a
    non-interactive shell inherits SIGINT ignored, and Python then installs no KeyboardInterrupt handler, so
    the Ctrl-C this test sends would never arrive; a terminal's Ctrl-C reaches a foreground command with it
    default."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.parametrize("group", [True, False], ids=["terminal's Ctrl-C", "parent only"])
def test_ctrl_c_stops_a_comparisons_workers_promptly(group: bool, tmp_path: Path) -> None:
    """Ctrl-C in a terminal reaches the whole process group; `kill -INT` may reach the parent alone."""
    config = CASES["tabular"][0]
    others = [str(EXPERIMENTS / f"{name}.yaml") for name in ("quiz_verbal_only", "quiz_handcoded")]
    args = ["compare", str(config), *others, "--seeds", "3"]
    process = subprocess.Popen(
        command(*args, "--episodes", "200000", "--workers", "2", "--out", str(tmp_path)),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
        preexec_fn=_interruptible,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(tmp_path.glob("*/events.out.tfevents.*"))) < 2:
        time.sleep(0.1)
    time.sleep(1.0)
    stopping = time.monotonic()
    if group:
        os.killpg(process.pid, signal.SIGINT)
    else:
        process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert time.monotonic() - stopping < 20
    assert process.returncode == 130 and b"Traceback" not in stderr
    stopped = sorted(run.name for run in tmp_path.iterdir() if (run / "checkpoints").is_dir())
    # Each worker trains a group of seeds of one learner: 3 learners x seeds (0, 1) and (2) on 2 workers are
    # six tasks; the first two ran (the joint learner's three seeds), the other four never started.
    assert groups([0, 1, 2], workers=2) == [(0, 1), (2,)]
    assert stopped == [f"quiz_joint_tabular__tabular__{seed}" for seed in range(3)]
    for run in stopped:
        assert any((tmp_path / run / "checkpoints").glob("episode-*.json"))
