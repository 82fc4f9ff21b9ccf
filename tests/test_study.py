"""`hmarl study` at tiny settings: every file with every field, a kill resumed to the uninterrupted study, and
bad input refused in one line."""

from __future__ import annotations

import fcntl
import json
import shutil
import subprocess
import time
from pathlib import Path

import pytest

from hmarl.cli import main
from hmarl.experiments.study import CEILING, JOINT, PLAN, experiment
from hmarl.files import write_json_atomic
from hmarl.paths import ROOT
from hmarl.sim.readings import READINGS
from tests.test_resume import command

TINY = [
    "--readings", "default,previous",
    "--learners", "tabular_joint,tabular_factored,tabular_verbal_only,tabular_handcoded",
    "--seeds", "2", "--episodes", "400", "--checkpoint-every", "50", "--workers", "2",
]  # fmt: skip
LEARNERS = ["tabular_joint", "tabular_factored", "tabular_verbal_only", "tabular_handcoded", CEILING[0]]


def _without_time(text: str) -> str:
    return "\n".join(line for line in text.splitlines() if not line.endswith(" s."))


def test_a_tiny_study_writes_every_file_and_a_killed_one_resumes_to_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    reference = tmp_path / "reference"
    assert main(["study", *TINY, "--out", str(reference)]) == 0
    results = json.loads((reference / "study.json").read_text(encoding="utf-8"))
    assert results["plan"]["seeds"] == [0, 1] and results["plan"]["episodes"] == 400
    assert results["paper"]["ratio_handcoded_over_verbal_only"] == pytest.approx(1.27 / 1.08)
    assert set(results["readings"]) == {"default", "previous"}
    for name, part in results["readings"].items():
        assert part["settings"] == READINGS[name].described()
        assert set(part["learners"]) == set(LEARNERS)
        for row in part["learners"].values():
            assert {"mean", "ci95", "seeds", "imitation_rate", "components", "per_episode"} <= set(row)
            assert len(row["seeds"]) == 2 and row["ci95"] is not None
            assert set(row["components"]) == {"correct_answer", "terminal", "repeated_state", "imitation"}
        assert set(part["gains"]) == {"tabular_joint", "tabular_factored", "ceiling"}
        for name, gain in part["gains"].items():
            expected = {"vs_handcoded"} if name == "ceiling" else {"vs_verbal_only", "vs_handcoded"}
            assert set(gain) == expected
            for value in gain.values():
                assert value["interval"][0] <= value["value"] <= value["interval"][1]
        assert set(part["ratio_handcoded_over_verbal_only"]) == {"tabular"}
        assert part["learners"]["tabular_verbal_only"]["imitation_rate"] == 0.0
    # the verbal-only learner never gestures: what earns the +1 does not touch it
    assert (
        results["readings"]["default"]["learners"]["tabular_verbal_only"]["seeds"]
        == (results["readings"]["previous"]["learners"]["tabular_verbal_only"]["seeds"])
    )
    assert (reference / "study.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    markdown = (reference / "study.md").read_text(encoding="utf-8")
    assert "| default | tabular_factored |" in markdown and "1.18" in markdown

    merges_into_the_study_of_both(reference, tmp_path, capsys)

    killed_dir = tmp_path / "killed"
    began = time.perf_counter()
    kill_after_checkpoints(["study", *TINY, "--out", str(killed_dir)], killed_dir, 12)
    killed_after = time.perf_counter() - began
    assert not (killed_dir / "study.json").exists(), "killed before the end"
    # the killed study's time, recorded up to its last beat (every 5 s; the process's start, its imports, is not in it)
    before = json.loads((killed_dir / "study_time.json").read_text(encoding="utf-8"))["wall_seconds"]
    assert killed_after - 15.0 < before <= killed_after
    runs = killed_dir / "runs"
    finished = {
        r.name: (r / "episodes.csv").stat().st_mtime_ns
        for r in runs.iterdir()
        if (r / "qtables.json").exists()
    }
    partial = {
        r.name: (r / "episodes.csv").stat().st_ino
        for r in runs.iterdir()
        if not (r / "qtables.json").exists() and list(r.glob("checkpoints/episode-*"))
    }
    assert partial, "some run was killed between two checkpoints"
    began = time.perf_counter()
    assert main(["study", "--resume", str(killed_dir)]) == 0
    resumed_for = time.perf_counter() - began
    # finished runs were kept as they were, the others continued from their checkpoints (not started again)
    assert {name: (runs / name / "episodes.csv").stat().st_mtime_ns for name in finished} == finished
    assert {name: (runs / name / "episodes.csv").stat().st_ino for name in partial} == partial
    for run in sorted((reference / "runs").iterdir()):
        again = killed_dir / "runs" / run.name
        assert (again / "episodes.csv").read_bytes() == (run / "episodes.csv").read_bytes(), run.name
    resumed = json.loads((killed_dir / "study.json").read_text(encoding="utf-8"))
    # a resumed study's time is every invocation's: the killed one's and the resumed one's
    assert before + 0.5 * resumed_for < resumed["wall_seconds"] <= before + resumed_for
    resumed.pop("wall_seconds"), results.pop("wall_seconds")
    assert resumed == results
    assert _without_time((killed_dir / "study.md").read_text(encoding="utf-8")) == _without_time(markdown)


def merges_into_the_study_of_both(
    reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Studies of one reading each (the reference's runs, summarised again) merge into the reference's study:
    the same study.json but for the time, and bad merges are refused in one line that names the file."""
    results = json.loads((reference / "study.json").read_text(encoding="utf-8"))
    parts = []
    for reading in ("previous", "default"):
        part = tmp_path / f"only_{reading}"
        for run in (reference / "runs").glob(f"{reading}__*"):
            shutil.copytree(run, part / "runs" / run.name)
        saved = json.loads((reference / PLAN).read_text(encoding="utf-8"))
        write_json_atomic(part / PLAN, {**saved, "readings": [reading]})
        assert main(["study", "--resume", str(part)]) == 0
        parts.append(part)
    capsys.readouterr()
    merged_dir = tmp_path / "merged"
    assert (
        main(["study", "--merge", str(parts[0]), str(parts[1] / "study.json"), "--out", str(merged_dir)]) == 0
    )
    merged = json.loads((merged_dir / "study.json").read_text(encoding="utf-8"))
    assert [part["readings"] for part in merged.pop("merged")] == [["previous"], ["default"]]
    assert merged.pop("wall_seconds") > 0
    assert list(merged["readings"]) == ["default", "previous"], "in the order of hmarl.sim.readings"
    assert merged == {key: value for key, value in results.items() if key != "wall_seconds"}
    assert (merged_dir / "study.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "| previous | tabular_factored |" in (merged_dir / "study.md").read_text(encoding="utf-8")

    other_seeds = tmp_path / "other_seeds.json"
    write_json_atomic(other_seeds, {**results, "plan": {**results["plan"], "seeds": [0, 1, 2]}})
    for sources, words in (
        ([parts[0], reference], ["'previous' is also in", str(reference / "study.json")]),
        ([parts[0], other_seeds], ["plan.seeds", str(other_seeds), "[0, 1, 2]"]),
        ([parts[0], tmp_path], ["holds no study.json", str(tmp_path)]),
        ([reference / PLAN], ["plan: missing", str(reference / PLAN)]),
    ):
        assert main(["study", "--merge", *map(str, sources), "--out", str(tmp_path / "refused")]) == 2
        error = capsys.readouterr().err
        assert len(error.strip().splitlines()) == 1 and all(word in error for word in words), error
    assert main(["study", "--merge", str(parts[0]), "--out", str(reference)]) == 2
    assert "a study's own directory" in capsys.readouterr().err
    assert not (tmp_path / "refused").exists()


def kill_after_checkpoints(args: list[str], out: Path, count: int) -> None:
    """Run `hmarl ARGS` and SIGKILL it once its runs under `out/runs` hold `count` checkpoints; return when its
    workers are gone too."""
    process = subprocess.Popen(command(*args), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    runs = out / "runs"
    while process.poll() is None and len(list(runs.glob("*/checkpoints/episode-*"))) < count:
        time.sleep(0.005)
    process.kill()
    process.wait()
    wait_for_the_workers(runs)


def wait_for_the_workers(runs: Path) -> None:
    """The killed study's workers die with it (PR_SET_PDEATHSIG): wait until none holds a run."""
    deadline = time.monotonic() + 20
    for lock in runs.glob("*/.lock"):
        with lock.open("rb") as stream:
            while True:
                try:
                    fcntl.flock(stream, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    fcntl.flock(stream, fcntl.LOCK_UN)
                    break
                except BlockingIOError:
                    assert time.monotonic() < deadline, (
                        f"{lock.parent.name} is still held: a worker outlived its study"
                    )
                    time.sleep(0.01)


def test_bad_input_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "study"
    out.mkdir()
    (out / "something").write_text("x", encoding="utf-8")
    assert main(["study", "--seeds", "1", "--episodes", "10", "--out", str(out)]) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(["study", "--readings", "default,literal", "--out", str(tmp_path / "a")]) == 2
    error = capsys.readouterr().err
    assert "--readings" in error and "'literal'" in error and len(error.strip().splitlines()) == 1
    assert main(["study", "--learners", "tabular_joint,tabular_joint", "--out", str(tmp_path / "b")]) == 2
    assert "--learners" in capsys.readouterr().err
    assert main(["study", "--resume", str(tmp_path / "nothing")]) == 2
    assert "not a study directory" in capsys.readouterr().err


def test_every_reading_and_learner_makes_a_configuration() -> None:
    for reading, named in READINGS.items():
        for learner in [*JOINT, "tabular_verbal_only", "neural_handcoded", CEILING[0]]:
            config = experiment(reading, learner)
            assert config.name == f"{reading}.{learner}"
            assert config.env.reading == named.reading and config.env.users == named.users
        assert experiment(reading, CEILING[0]).agent.nonverbal == "oracle"


def test_the_published_study_is_the_merge_of_its_parts(tmp_path: Path) -> None:
    """docs/study holds the merge of the studies kept in docs/study/parts, one per reading, and every reading."""
    parts = sorted((ROOT / "docs" / "study" / "parts").glob("*.json"))
    assert main(["study", "--merge", *map(str, parts), "--out", str(tmp_path / "merged")]) == 0
    merged = json.loads((tmp_path / "merged" / "study.json").read_text(encoding="utf-8"))
    published = json.loads((ROOT / "docs" / "study" / "study.json").read_text(encoding="utf-8"))
    assert merged == published
    assert list(published["readings"]) == list(READINGS)
    assert published["plan"]["seeds"] == list(range(10)) and published["plan"]["episodes"] == 10_000
