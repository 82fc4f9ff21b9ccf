"""`--ray`: a study on a local two-node Ray cluster that loses a node mid-study ends with the files of the
same study run without Ray, whether the runs are written where every node sees them or sent back to the
driver; Ray is imported only when asked for, and its absence is one line naming the extra."""

from __future__ import annotations

import filecmp
import json
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from hmarl.cli import main

STUDY = ["--readings", "default", "--learners", "tabular_joint", "--seeds", "2", "--episodes", "3000"]
STUDY += ["--checkpoint-every", "100", "--workers", "2"]


def command(*args: str) -> list[str]:
    return [sys.executable, "-m", "hmarl", *args]


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("without-ray") / "study"
    assert main(["study", *STUDY, "--out", str(out)]) == 0
    return out


@pytest.fixture
def cluster(monkeypatch: pytest.MonkeyPatch) -> Iterator[Any]:
    from ray.cluster_utils import Cluster  # make test installs the extra: the test runs wherever CI does

    # Ray's workers run at niceness 15 unless told otherwise: beside the other tests they would get ~1/20 of a
    # core
    monkeypatch.setenv("RAY_worker_niceness", "0")
    made = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    made.add_node(num_cpus=1)
    made.wait_for_nodes()
    try:
        yield made
    finally:
        made.shutdown()  # type: ignore[no-untyped-call]


def _mid_run(runs: Path) -> list[Path]:
    """The runs under way: a checkpoint written, the learner's files not yet."""
    return [
        run
        for run in (runs.iterdir() if runs.is_dir() else [])
        if list(run.glob("checkpoints/episode-*")) and not (run / "qtables.json").exists()
    ]


def _same_files(left: Path, right: Path) -> list[str]:
    """The files that differ between two run directories (TensorBoard's event files, named by host, process
    and time, and the lock file left aside); [] when every other file is byte for byte the same."""
    differ = []
    names = {
        str(path.relative_to(root))
        for root in (left, right)
        for path in root.rglob("*")
        if path.is_file() and path.name != ".lock" and not path.name.startswith("events.out.tfevents")
    }
    for name in sorted(names):
        if not (left / name).is_file() or not (right / name).is_file():
            differ.append(f"{name} (in one only)")
        elif not filecmp.cmp(left / name, right / name, shallow=False):
            differ.append(name)
    return differ


@pytest.mark.slow
@pytest.mark.parametrize("storage", ["shared", "driver"])
def test_a_study_that_loses_a_node_ends_as_without_ray(
    storage: str, reference: Path, cluster: Any, tmp_path: Path
) -> None:
    out = tmp_path / "study"
    driver = subprocess.Popen(
        command("study", *STUDY, "--ray", cluster.address, "--ray-storage", storage, "--out", str(out)),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    deadline = time.monotonic() + 300
    # both nodes (one CPU each) are training a run: the worker node's is lost mid-run
    while len(_mid_run(out / "runs")) < 2 and driver.poll() is None:
        assert time.monotonic() < deadline, "the runs never got under way"
        time.sleep(0.01)
    [worker] = [node for node in cluster.list_all_nodes() if node is not cluster.head_node]
    cluster.remove_node(worker)
    _, stderr = driver.communicate(timeout=600)
    assert driver.returncode == 0, stderr.decode()
    for run in sorted((reference / "runs").iterdir()):
        assert _same_files(run, out / "runs" / run.name) == [], run.name
    resumed = [run.name for run in (out / "runs").iterdir() if len(list(run.glob("events.out.*"))) > 1]
    assert resumed, "no run was resumed: the node was lost between two runs"
    results, expected = (json.loads((d / "study.json").read_text()) for d in (out, reference))
    results.pop("wall_seconds"), expected.pop("wall_seconds")
    assert results == expected
    assert not list(out.glob(".hmarl-ray-*")), "the driver's storage token was left behind"


@pytest.mark.slow
def test_compare_on_a_ray_of_its_own_equals_compare_without(tmp_path: Path) -> None:
    configs = [str(_experiment(name)) for name in ("quiz_joint_tabular", "quiz_handcoded")]
    args = ["compare", *configs, "--seeds", "2", "--episodes", "300", "--workers", "2"]
    assert main([*args, "--out", str(tmp_path / "pool")]) == 0
    done = subprocess.run(
        command(*args, "--ray", "--out", str(tmp_path / "ray")), capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr
    pool, ray = (json.loads((tmp_path / d / "results.json").read_text()) for d in ("pool", "ray"))
    assert pool == ray and len(pool["learners"]) == 2


def test_ray_is_imported_only_with_the_flag(tmp_path: Path) -> None:
    out = tmp_path / "compare"
    script = (
        "import sys\nfrom hmarl.cli import main\n"
        f"code = main(['compare', {str(_experiment('quiz_verbal_only'))!r}, '--seeds', '1', '--episodes', "
        f"'5', "
        f"'--workers', '1', '--out', {str(out)!r}])\n"
        "print(code, 'ray' in sys.modules)\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert done.stdout.split()[-2:] == ["0", "False"], done.stderr


def test_without_the_extra_the_flag_names_it(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # what an environment without Ray gives: ImportError
    for args in (
        ["study", *STUDY],
        ["reproduce", "--seeds", "1"],
        ["compare", str(_experiment("quiz_handcoded"))],
    ):
        assert main([*args, "--ray", "--out", str(tmp_path / args[0])]) == 2
        error = capsys.readouterr().err.strip()
        assert "pip install 'hmarl[ray]'" in error and "--ray" in error and len(error.splitlines()) == 1
        assert not (tmp_path / args[0]).exists()
    assert main(["study", *STUDY, "--ray-storage", "driver", "--out", str(tmp_path / "s")]) == 2
    assert "--ray" in capsys.readouterr().err


def _experiment(name: str) -> Path:
    from hmarl.paths import CONFIGS

    return CONFIGS / "experiments" / f"{name}.yaml"
