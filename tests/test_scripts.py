"""The one-page training scripts are the library's algorithm: the tabular one, written out in full over the
rollout, learns the very Q-values of `hmarl train` with the same experiment and seed."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import pytest

from hmarl.learners import TabularLearner
from hmarl.paths import CONFIGS, ROOT
from hmarl.runs.config import load_experiment
from hmarl.runs.training import train


def script(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("seed", [0, 4])
def test_the_tabular_script_learns_what_hmarl_train_learns(seed: int, tmp_path: Path) -> None:
    page = script("train_tabular")
    tables = page.main(page.Args(episodes=200, seed=seed, out=str(tmp_path / "script")))
    config = load_experiment(CONFIGS / "experiments" / "quiz_joint_tabular.yaml")
    learner = train(config, out=tmp_path / "run", episodes=200, seed=seed).learner
    assert isinstance(learner, TabularLearner)
    library = {
        (index, state, action): q
        for index, table in enumerate(learner.tables)
        for state, row in table.items()
        for action, q in row.items()
    }
    assert len(library) > 1000
    assert tables.q == library  # every Q-value, to the bit
