"""`hmarl simulate` prints the very dialogues written in tests/golden/, so that a refactor of the walker is
proven byte for byte against output written before it.

The files were written by `hmarl simulate` once each seed was spawned into named streams (`hmarl.seeding`; the
files before then came from the executor as the one walker, and before that from simulate's own walk): with a
random robot for a few seeds and a step cap, and with the greedy policies of short, seeded training runs of
the joint learner and of the hand-coded baseline (whose gesture restriction the policy must keep). Seeded runs
are reproducible bit for bit, so they must match byte for byte.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from hmarl.cli import main
from hmarl.paths import CONFIGS

GOLDEN = Path(__file__).parent / "golden"


@pytest.mark.parametrize(
    ("arguments", "golden"),
    [
        (["--seed", "0"], "simulate_seed0.txt"),
        (["--seed", "3"], "simulate_seed3.txt"),
        (["--seed", "7"], "simulate_seed7.txt"),
        (["--seed", "2", "--max-steps", "5"], "simulate_seed2_max5.txt"),
    ],
)
def test_random_robot_dialogues_are_unchanged(
    arguments: list[str], golden: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["simulate", *arguments]) == 0
    assert capsys.readouterr().out == (GOLDEN / golden).read_text()


@pytest.mark.parametrize(
    ("experiment", "train_seed", "seed", "golden"),
    [
        ("quiz_joint_tabular.yaml", 1, 3, "simulate_policy_joint.txt"),
        ("quiz_handcoded.yaml", 0, 5, "simulate_policy_handcoded.txt"),
    ],
)
def test_greedy_policy_dialogues_are_unchanged(
    experiment: str,
    train_seed: int,
    seed: int,
    golden: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    run = tmp_path / "run"
    config = str(CONFIGS / "experiments" / experiment)
    assert main(["train", config, "--episodes", "150", "--seed", str(train_seed), "--out", str(run)]) == 0
    capsys.readouterr()
    assert main(["simulate", "--policy", str(run), "--seed", str(seed)]) == 0
    heading, rest = capsys.readouterr().out.split("\n", 1)
    assert heading.startswith(f"A simulated dialogue (seed {seed}); the greedy policy of ")
    assert rest == (GOLDEN / golden).read_text()
