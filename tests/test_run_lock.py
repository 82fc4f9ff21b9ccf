"""One process per run directory: a second resume, a `train --out` onto a run in use and a `play --learn
--save` into one are refused in one line that names the holder, and the run ends equal to one never disturbed.
"""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import pytest

from hmarl.cli import main
from hmarl.errors import ConfigError
from hmarl.runs.directory import RunLock
from tests.test_resume import CASES, command, start, wait_for_a_checkpoint

TABULAR, _ = CASES["tabular"]
SETTINGS = ["train.episodes=6000", "train.checkpoint_every=1000", "train.keep_checkpoints=2"]


def wait_until_held(process: subprocess.Popen[bytes], out: Path) -> None:
    lock = out / RunLock.FILE
    while process.poll() is None:
        if lock.is_file() and f"process {process.pid} " in lock.read_text(encoding="utf-8"):
            return
        time.sleep(0.01)
    raise AssertionError(f"the process ended before holding the run: {process.communicate()}")


@pytest.mark.slow
def test_a_second_process_on_a_run_is_refused_and_the_run_stays_whole(tmp_path: Path) -> None:
    reference = tmp_path / "reference"
    first = start(TABULAR, SETTINGS, reference)
    assert first.wait() == 0, first.communicate()

    out = tmp_path / "run"
    killed = start(TABULAR, SETTINGS, out)
    assert wait_for_a_checkpoint(killed, out)
    killed.kill()
    killed.wait()
    (out / "checkpoints" / ".episode-00009999.json.abc.tmp").write_bytes(b"half a checkpoint")

    resuming = subprocess.Popen(
        command("train", "--resume", str(out)), stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    wait_until_held(resuming, out)
    second = subprocess.run(command("train", "--resume", str(out)), capture_output=True, text=True)
    onto = subprocess.run(
        command("train", str(TABULAR), "--out", str(out), "--force"), capture_output=True, text=True
    )
    assert resuming.poll() is None, "the first resume must still be running for this test to mean anything"
    for refused in (second, onto):
        assert refused.returncode == 2, refused
        lines = refused.stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in refused.stderr, refused.stderr
        assert f"in use by process {resuming.pid} (" in lines[0] and str(out) in lines[0], lines[0]
    assert resuming.wait() == 0, resuming.communicate()
    assert (out / "episodes.csv").read_bytes() == (reference / "episodes.csv").read_bytes()
    assert not list((out / "checkpoints").glob(".*.tmp")), "a resume removes a killed write's temporary file"
    # The lock died with its process: the finished run can be resumed (to more episodes) at once.
    again = subprocess.run(command("train", "--resume", str(out), "--episodes", "6001"), capture_output=True)
    assert again.returncode == 0, again.stderr


def test_play_learning_into_a_run_in_use_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    held = tmp_path / "held"
    held.mkdir()
    with RunLock.acquire(held, option="--out"):
        code = main(["play", "--learn", "--save", str(held), "--transcript", str(tmp_path / "t.jsonl")])
        error = capsys.readouterr().err
        assert code == 2 and len(error.strip().splitlines()) == 1, error
        assert f"--save: is in use by process {os.getpid()} (" in error, error
        assert not (tmp_path / "t.jsonl").exists(), "nothing is left behind by a refused session"
    with RunLock.acquire(held, option="--out"):  # released: it can be held again
        pass


def test_a_lock_names_its_holder_and_refuses_a_second_holder(tmp_path: Path) -> None:
    holding = rf"--resume: is in use by process {os.getpid()} \("
    with RunLock.acquire(tmp_path, option="--resume"), pytest.raises(ConfigError, match=holding):
        RunLock.acquire(tmp_path, option="--resume")
