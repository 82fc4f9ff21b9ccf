"""The Python API's one door (`import hmarl`): light to import, its documented lines run as written, and a
policy's decision in a state is the hierarchy's greedy choice there, whatever the learner."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hmarl
from hmarl.cli import main
from hmarl.paths import CONFIGS, ROOT, SHIPPED_POLICY
from hmarl.runs.evaluation import load_run


def test_import_hmarl_loads_nothing_until_the_api_is_used() -> None:
    probe = (
        "import sys, hmarl; print(sorted(m for m in sys.modules if m.startswith('hmarl')), "
        "'numpy' in sys.modules, 'torch' in sys.modules); hmarl.Policy; print('hmarl.api' in sys.modules)"
    )
    printed = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    assert printed.split("\n")[:2] == ["['hmarl', 'hmarl.version'] False False", "True"]
    assert sorted(hmarl.__all__) == ["Decision", "Policy", "__version__", "load"]
    with pytest.raises(AttributeError, match="no attribute 'loads'"):
        hmarl.loads  # noqa: B018 - the attribute access is the test


def test_the_lines_of_docs_api_run_as_written() -> None:
    code = "\n".join(re.findall(r"```python\n(.*?)```", (ROOT / "docs" / "api.md").read_text(), re.S))
    assert code.count("\n") >= 10
    done = subprocess.run(
        [sys.executable, "-W", "error", "-c", code], cwd=ROOT, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert "('root', 'robot_asks')" in done.stdout


@pytest.fixture(scope="module")
def neural_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("api") / "neural"
    experiment = CONFIGS / "experiments" / "quiz_joint_neural.yaml"
    assert main(["train", str(experiment), "--episodes", "20", "--out", str(out)]) == 0
    return out


@pytest.mark.parametrize("kind", ["tabular", "neural"])
def test_a_decision_is_the_hierarchys_greedy_choice_in_that_state(kind: str, neural_run: Path) -> None:
    """Along greedy dialogues of the run's own executor: asked of the subtask in control, the policy makes the
    executor's choice (but where equal values tie); asked of no subtask, it finds the executor's call stack,
    or says that the state does not tell which child is running, naming the one that is among those it could
    be."""
    policy = hmarl.load(SHIPPED_POLICY if kind == "tabular" else neural_run)
    assert policy.kind == kind
    domain = policy.domain
    trained = load_run(SHIPPED_POLICY if kind == "tabular" else neural_run)
    executor = trained.executor(trained.env())
    agreed = descended = ambiguous = 0
    for seed in range(8):
        for step in executor.rollout(np.random.default_rng(seed), explore=False, seed=seed):
            state = domain.describe(step.state)
            top = domain.subtasks[step.stack[-1]].name
            chosen = (domain.verbal[step.verbal].name, domain.nonverbal[step.nonverbal].name)
            asked = policy.decide(state, subtask=top)
            values = policy.values(state, subtask=top)
            if list(values.values()).count(max(values.values())) == 1:
                assert (asked.verbal, asked.gesture) == chosen and asked.value == max(values.values())
            stack = tuple(domain.subtasks[i].name for i in step.stack)
            try:
                found = policy.decide(state)
            except ValueError as error:
                assert "could be running" in str(error) and repr(stack[1]) in str(error)
                ambiguous += 1
                continue
            assert found.path == stack and (found.path[-1] != top or found.subtask == top)
            if found == asked:
                agreed += 1
            descended += len(found.path) > 1
    assert agreed > 20 and descended > 0, (agreed, descended, ambiguous)


_COUNTING = """
import collections, json, pathlib, sys
reads = collections.Counter()
read_text = pathlib.Path.read_text
def counting(self, *args, **kwargs):
    reads[str(self.resolve())] += 1
    return read_text(self, *args, **kwargs)
pathlib.Path.read_text = counting
import hmarl
policy = hmarl.load(sys.argv[1])
policy.decide({})
loaded = dict(reads)
policy.make_env()
print(json.dumps([loaded, {path: count - loaded.get(path, 0) for path, count in reads.items()}]))
"""


@pytest.mark.parametrize("nonverbal", ["joint", "handcoded", "population"])
def test_a_run_is_loaded_reading_each_of_its_files_once(nonverbal: str, tmp_path: Path) -> None:
    """`hmarl.load` reads the run's files, the domain file and what its gestures need, each once (a policy
    with learnt gestures needs no simulator file; the population-fixed gestures draw its users); a new
    environment then reads the simulator's files once (its questions and its users' intuitive gestures), the
    domain not again."""
    run = SHIPPED_POLICY
    if nonverbal != "joint":
        run = tmp_path / "run"
        sets = ["--set", f"agent.nonverbal={nonverbal}"]
        assert main(["train", "quiz_handcoded", *sets, "--episodes", "5", "--out", str(run)]) == 0
    done = subprocess.run(
        [sys.executable, "-c", _COUNTING, str(run)], capture_output=True, text=True, timeout=300, cwd=ROOT
    )
    assert done.returncode == 0, done.stderr
    loaded, made = __import__("json").loads(done.stdout)
    ours = {path: count for path, count in loaded.items() if "/.cache/" not in path}
    assert all(count == 1 for count in ours.values()), ours
    files = {Path(path).name for path in ours}
    assert {"run.json", "quiz.yaml"} <= files
    assert ("quiz_users.yaml" in files) == (nonverbal == "population")
    # the hand-coded mapping, which is also the simulated users' intuitive gestures
    assert ("quiz_handcoded_gestures.yaml" in files) == (nonverbal != "joint")
    assert {Path(path).name: count for path, count in made.items() if count} == {
        "quiz_users.yaml": 1,
        "questions.yaml": 1,
        "quiz_handcoded_gestures.yaml": 1,
    }


def test_a_state_or_subtask_the_domain_does_not_have_is_named() -> None:
    policy = hmarl.load(SHIPPED_POLICY)
    with pytest.raises(ValueError, match=r"'Mood' is not a variable of quiz .*Salutation"):
        policy.decide({"Mood": "happy"})
    with pytest.raises(ValueError, match="Salutation: 'hi' is not one of its values"):
        policy.decide({"Salutation": "hi"})
    with pytest.raises(ValueError, match=r"'game' is not a subtask of quiz .*robot_asks"):
        policy.decide({}, subtask="game")
    assert policy.state({}) == tuple(v.initial for v in policy.domain.variables)
