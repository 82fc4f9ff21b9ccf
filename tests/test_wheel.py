"""The wheel works outside the checkout: built from this tree, installed into a fresh environment, and run
from an empty directory, it finds the domains, simulators, experiments and the policy that ship with it, names
a shipped experiment without a path, and writes nothing into the installed package."""

from __future__ import annotations

import hashlib
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

from hmarl.paths import ROOT


def _digest(directory: Path) -> dict[str, str]:
    return {
        str(path.relative_to(directory)): hashlib.sha256(path.read_bytes()).hexdigest()
        for path in sorted(directory.rglob("*"))
        if path.is_file() and "__pycache__" not in path.parts
    }


@pytest.mark.slow
def test_an_installed_wheel_simulates_evaluates_trains_and_plays_from_an_empty_directory(
    tmp_path: Path,
) -> None:
    wheels = tmp_path / "wheels"
    built = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-qq", "--no-deps", "-w", str(wheels), str(ROOT)],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert built.returncode == 0, built.stderr
    (wheel,) = wheels.glob("hmarl-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for shipped in (
        "configs/experiments/quiz_joint_tabular.yaml",
        "configs/sim/questions.yaml",
        "configs/domains/quiz.yaml",
        "checkpoints/quiz_joint/qtables.json",
        "configs/studies/quiz_pilot.yaml",
    ):
        assert f"hmarl/_shipped/{shipped}" in names, shipped
    assert {"hmarl/serve/assets/app.js", "hmarl/serve/assets/style.css"} <= names  # the study's page
    assert "hmarl/runs/templates/users.yaml" in names  # what hmarl init fills in

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    python = venv / "bin" / "python"
    site = Path(
        subprocess.run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    )
    # The dependencies (torch among them) from this environment, as a path: no new download of a CUDA build.
    # Only the directory goes on sys.path, not its .pth files, so this checkout's editable hmarl stays out.
    (site / "dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    installed = subprocess.run(
        [str(python), "-m", "pip", "install", "-qq", "--no-deps", "--no-index", str(wheel)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert installed.returncode == 0, installed.stderr
    package = site / "hmarl"
    before = _digest(package)

    empty = tmp_path / "empty"
    empty.mkdir()

    def hmarl(*args: str, typed: str | None = None) -> str:
        done = subprocess.run(
            [str(venv / "bin" / "hmarl"), *args],
            cwd=empty,
            input=typed,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert done.returncode == 0, (args, done.stdout[-2000:], done.stderr[-2000:])
        return done.stdout

    where = subprocess.run(
        [str(python), "-c", "import hmarl.paths as p; print(p.ROOT); print(p.SHIPPED_POLICY.is_dir())"],
        cwd=empty,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    assert where == [str(package / "_shipped"), "True"]
    study = subprocess.run(
        [
            str(python),
            "-c",
            "from hmarl.paths import CONFIGS; from hmarl.serve.studyfile import read_study; "
            "study = read_study(CONFIGS / 'studies' / 'quiz_pilot.yaml'); "
            "print(all(c.run.is_dir() for c in study.conditions))",
        ],
        cwd=empty,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    assert study == ["True"]  # the shipped study finds the shipped policy
    assert "robot:" in hmarl("simulate", "--seed", "1")
    assert "the policy that ships" in hmarl("evaluate", "--episodes", "5")
    assert "run written to runs/first" in hmarl(
        "train", "quiz_joint_tabular", "--episodes", "50", "--out", "runs/first"
    )
    assert "greedy policy of runs/first" in hmarl("evaluate", "runs/first", "--episodes", "5")
    shipped_quiz = package / "_shipped" / "configs" / "domains" / "quiz.yaml"
    assert "wrote 6 files into mine" in hmarl("init", str(shipped_quiz), "--out", "mine")
    # The shipped policy; each line a reply with no gesture (`[]`), then the end of input.
    played = hmarl("play", "--seed", "1", typed="My name is Kim []\nyes []\nyes []\n")
    assert "robot:" in played
    (transcript,) = (empty / "runs").glob("quiz_joint-play-*.jsonl")
    assert len(transcript.read_text().splitlines()) == 3
    assert _digest(package) == before, "a command wrote into the installed package"
