"""The neural learner trained normally: Taxi's optimum, and the tabular learner's reward on the Quiz.

Tolerances come from measurement (docs/neural.md): the factored learner's greedy Taxi return was 7.93, the
optimum, for seeds 0, 1 and 2 after 1000 episodes; on the Quiz, over the last 1000 of 3000 episodes with the
same seed, neural minus tabular was +6.3, +7.8, +3.8, +15.7, +5.2, +5.5 for seeds 0 to 5 (`hmarl compare
quiz_joint_neural.yaml quiz_joint_tabular.yaml --seeds 6 --episodes 3000`; +2.9, +9.2, +3.9, +9.4, +4.7, +7.1
with the users of the seeding before `hmarl.seeding`): the neural learner is never worse, and single seeds
spread by 20 between each other, so the comparison is paired by seed and the band is [-4, +20] around the
tabular learner's mean: what is checked is that the neural learner is not worse.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hmarl.domain.loader import load_domain
from hmarl.envs.bound import BoundEnv
from hmarl.paths import CONFIGS
from hmarl.runs.config import load_experiment
from hmarl.runs.evaluation import evaluate
from hmarl.runs.training import train
from tests.test_taxi import optimal_values

EXPERIMENTS = CONFIGS / "experiments"


@pytest.mark.slow
def test_factored_neural_learner_reaches_the_taxi_optimum(tmp_path: Path) -> None:
    config = load_experiment(EXPERIMENTS / "taxi_neural.yaml")
    assert config.agent.neural.head == "factored"
    train(config, out=tmp_path / "run", seed=1)
    evaluation = evaluate(tmp_path / "run")
    env = BoundEnv(load_domain(config.env.domain))
    values = optimal_values(env)
    optimum = float(np.mean([values[env.encode(s)] for s in env.start_states]))
    assert evaluation.episodes == 300
    assert abs(evaluation.mean_reward - optimum) <= 0.1, (evaluation.mean_reward, optimum)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 3])
def test_neural_learner_earns_the_tabular_learners_quiz_reward(seed: int, tmp_path: Path) -> None:
    means = {
        name: train(
            load_experiment(EXPERIMENTS / f"{name}.yaml"), out=tmp_path / name, episodes=3000, seed=seed
        ).mean_last(1000)
        for name in ("quiz_joint_tabular", "quiz_joint_neural")
    }
    difference = means["quiz_joint_neural"] - means["quiz_joint_tabular"]
    assert -4.0 <= difference <= 20.0, means
