"""Training runs: seeded reproducibility, what a run writes, save/load round trips, evaluation, the CLI."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from hmarl.cli import main
from hmarl.errors import ConfigError
from hmarl.paths import CONFIGS
from hmarl.runs.config import load_experiment
from hmarl.runs.evaluation import evaluate, load_run
from hmarl.runs.factory import make_env, make_executor
from hmarl.runs.training import train

COLUMNS = (
    "episode",
    "reward",
    "length",
    "correct_answer",
    "terminal",
    "repeated_state",
    "imitation",
    "correct_answers",
    "terminals",
    "repeated_states",
    "imitations",
    "truncated",
)

JOINT = CONFIGS / "experiments" / "quiz_joint_tabular.yaml"


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("runs")
    config = load_experiment(JOINT)
    out = {}
    for name, seed in (("a", 3), ("b", 3), ("c", 4)):
        out[name] = base / name
        train(config, out=out[name], episodes=150, seed=seed)
    return out


def test_same_seed_identical_q_tables_and_episodes(runs: dict[str, Path]) -> None:
    assert (runs["a"] / "qtables.json").read_bytes() == (runs["b"] / "qtables.json").read_bytes()
    assert (runs["a"] / "episodes.csv").read_bytes() == (runs["b"] / "episodes.csv").read_bytes()


def test_other_seed_other_q_tables(runs: dict[str, Path]) -> None:
    assert (runs["a"] / "qtables.json").read_bytes() != (runs["c"] / "qtables.json").read_bytes()


def test_episodes_csv_has_a_row_per_episode_with_the_reward_parts(runs: dict[str, Path]) -> None:
    with (runs["a"] / "episodes.csv").open() as stream:
        rows = list(csv.DictReader(stream))
    assert tuple(rows[0]) == COLUMNS
    assert [int(r["episode"]) for r in rows] == list(range(150))
    for row in rows:
        parts = sum(
            float(row[name]) for name in ("correct_answer", "terminal", "repeated_state", "imitation")
        )
        assert parts == pytest.approx(float(row["reward"]))
        assert int(row["length"]) >= 1


def test_saved_tables_load_back_and_act_the_same(runs: dict[str, Path]) -> None:
    trained = load_run(runs["a"])
    config, seed, loaded = trained.config, trained.seed, trained.learner
    assert seed == 3 and config.name == "quiz_joint_tabular"
    saved = json.loads((runs["a"] / "qtables.json").read_text())
    assert saved.pop("run") == {"domain": "quiz", "kind": "tabular", "nonverbal": "joint", "handcoded": None}
    assert loaded.state_dict() == saved
    env = make_env(config, seed=seed)
    greedy = [
        make_executor(config, loaded, env).run_episode(
            np.random.default_rng(0), explore=False, learn=False, seed=9
        )
        for _ in range(2)
    ]
    assert greedy[0] == greedy[1]
    # Loaded tables keep training where they stopped.
    make_executor(config, loaded, env).run_episode(np.random.default_rng(0), seed=1)
    assert loaded.state_dict()["subtasks"] != saved["subtasks"]


def test_evaluate_reports_mean_and_interval(
    runs: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    evaluation = evaluate(runs["a"], episodes=30, seed=5)
    assert evaluation.episodes == 30 and evaluation.ci95 is not None and evaluation.ci95 > 0
    assert evaluate(runs["a"], episodes=30, seed=5) == evaluation
    assert main(["evaluate", str(runs["a"]), "--episodes", "30", "--seed", "5", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == evaluation.as_json()
    assert set(printed) == {"mean_reward", "ci95", "episodes", "components"}


def test_train_command_writes_the_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    assert main(["train", str(JOINT), "--episodes", "20", "--seed", "1", "--out", str(out)]) == 0
    assert "mean reward over the last 20" in capsys.readouterr().out
    names = {p.name for p in out.iterdir()}
    assert {"config.yaml", "run.json", "episodes.csv", "checkpoints", "qtables.json"} <= names
    assert any(name.startswith("events.out.tfevents.") for name in names)


def test_bad_experiment_file_names_the_key(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    text = JOINT.read_text().replace("../", str(JOINT.parent.parent) + "/")
    for wrong, key, value in (
        (text.replace("epsilon: 0.01", "epsilon: 1.5"), "agent.tabular.epsilon", "1.5"),
        (text.replace("nonverbal: joint", "nonverbal: sometimes"), "agent.nonverbal", "'sometimes'"),
        (text.replace("episodes: 10000", "episodes: -3"), "train.episodes", "-3"),
        (text.replace("quiz_users.yaml", "nobody.yaml"), "env.sim", "nobody.yaml"),
        (
            text.replace("    epsilon: 0.01", "    epsilon: 0.01\n    eps: 3"),
            "agent.tabular.eps",
            "unknown key",
        ),
        (
            text.replace("alpha_schedule: visits", "alpha_schedule: often"),
            "agent.tabular.alpha_schedule",
            "'often'",
        ),
        (text.replace("kind: tabular", "kind: deep"), "agent.kind", "'deep'"),
        (text.replace("    gamma: 0.99", "    gamma: high"), "agent.tabular.gamma", "'high'"),
        # The layout before the learner's settings had their own group: named, not silently ignored.
        (
            text.replace("  tabular:\n    gamma: 0.99", "  gamma: 0.99\n  tabular:"),
            "agent.gamma",
            "unknown key",
        ),
    ):
        path.write_text(wrong)
        with pytest.raises(ConfigError) as caught:
            load_experiment(path)
        assert caught.value.file == str(path)
        assert caught.value.key == key and value in caught.value.message


@pytest.mark.parametrize(("episodes", "fewest"), [(200, 100), (450, 100), (10_000, 200)])
def test_every_curve_has_at_least_100_points_the_first_ones_early(
    episodes: int, fewest: int, tmp_path: Path
) -> None:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from hmarl.runs.monitor import PointSchedule

    schedule = PointSchedule.of(log_every=50, episodes=episodes)
    steps = [done for done in range(1, episodes + 1) if done in schedule]
    assert len(steps) >= fewest
    assert steps[:3] == [1, 2, 4], "the first points come early"
    if episodes > 1000:
        return  # the schedule alone: a long run is trained by the slow tests
    config = load_experiment(JOINT)
    out = tmp_path / "run"
    train(config, out=out, episodes=episodes, seed=0)
    accumulator = EventAccumulator(str(out))
    accumulator.Reload()
    rewards = accumulator.Scalars("episode/reward")
    assert [point.step for point in rewards] == sorted({*steps, episodes}), "and one where the run ends"
    assert len(rewards) >= 100
    for tag in accumulator.Tags()["scalars"]:
        if tag.startswith("subtask/") and tag.endswith("/updates"):  # 0 where a subtask made no update
            first = accumulator.Scalars(tag)[0].step
            assert len(accumulator.Scalars(tag)) == sum(1 for p in rewards if p.step >= first), tag
    with (out / "episodes.csv").open(encoding="utf-8") as stream:
        first = [float(row["reward"]) for row in csv.DictReader(stream)][: steps[1]]
    assert rewards[1].value == pytest.approx(np.mean(first[steps[0] :]), rel=1e-6)
