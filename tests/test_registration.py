"""A pre-registered plan (`hmarl.registration`, `hmarl study --plan`): its schema checked key by key, refused
unless git holds it as it is, run exactly as written, its hypotheses tested as registered."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy import stats

from hmarl.cli import main
from hmarl.errors import ConfigError
from hmarl.registration import committed, confirm, read_registration
from hmarl.stats import bonferroni, compare, holm, one_sided, tost_p

PLAN = {
    "title": "a small confirmation",
    "registered": "2026-12-22",
    "stopping": "none: every planned seed runs",
    "alpha": 0.05,
    "multiplicity": "holm",
    "run": {
        "readings": ["default"],
        "learners": ["tabular_joint", "tabular_verbal_only", "tabular_handcoded"],
        "seeds": "5-6",
        "episodes": 30,
        "oracle": False,
    },
    "hypotheses": {
        "H1": {
            "claim": "the joint table beats the verbal-only one",
            "kind": "greater",
            "compare": ["tabular_joint", "tabular_verbal_only"],
            "under": "default",
        },
        "H2": {
            "claim": "the joint table and the file are equivalent",
            "kind": "equivalent",
            "test": "tost",
            "margin": 8.0,
            "compare": ["tabular_joint", "tabular_handcoded"],
            "under": "default",
        },
    },
    "families": {"primary": ["H1", "H2"]},
}


def _git(repo: Path, *args: str) -> str:
    done = subprocess.run(
        ["git", "-c", "user.name=t", "-c", "user.email=t@t", *args],
        cwd=repo,
        capture_output=True,
        text=True,
        check=True,
    )
    return done.stdout.strip()


def _repo(tmp_path: Path, plan: dict[str, object] = PLAN) -> Path:
    """A git repository holding `docs/confirm/plan.yaml`, committed."""
    repo = tmp_path / "repo"
    (repo / "docs" / "confirm").mkdir(parents=True)
    _git(repo, "init", "-q")
    path = repo / "docs" / "confirm" / "plan.yaml"
    path.write_text(yaml.safe_dump(plan, sort_keys=False), encoding="utf-8")
    _git(repo, "add", "docs/confirm/plan.yaml")
    _git(repo, "commit", "-q", "-m", "the plan, alone")
    return path


@pytest.mark.parametrize(
    ("change", "key"),
    [
        (lambda p: p.pop("stopping"), "stopping"),
        (lambda p: p.update(alpha=1.5), "alpha"),
        (lambda p: p.update(multiplicity="fdr"), "multiplicity"),
        (lambda p: p["hypotheses"]["H1"].update(kind="better"), "hypotheses.H1.kind"),
        (lambda p: p["hypotheses"]["H1"].update(test="tost"), "hypotheses.H1.test"),
        (lambda p: p["hypotheses"]["H2"].update(margin=0), "hypotheses.H2.margin"),
        (lambda p: p["hypotheses"]["H1"].update(compare=["tabular_joint"]), "hypotheses.H1"),
        (lambda p: p["families"].update(primary=["H1", "H3"]), "families.primary"),
        (lambda p: p["families"].update(primary=["H1"]), "families"),
        (lambda p: p["families"].update(second=["H1"]), "families.second"),
        (lambda p: p.update(extra=1), "extra"),
    ],
)
def test_a_plan_file_is_checked_key_by_key(tmp_path: Path, change: object, key: str) -> None:
    plan = json.loads(json.dumps(PLAN))
    change(plan)  # type: ignore[operator]
    path = tmp_path / "plan.yaml"
    path.write_text(yaml.safe_dump(plan), encoding="utf-8")
    with pytest.raises(ConfigError) as raised:
        read_registration(path)
    assert any(e.file == str(path) and e.key == key for e in raised.value.every()), str(raised.value)


def test_git_must_hold_the_plan_as_it_is(tmp_path: Path) -> None:
    alone = tmp_path / "plan.yaml"
    alone.write_text(yaml.safe_dump(PLAN), encoding="utf-8")
    with pytest.raises(ConfigError, match="git repository"):
        committed(read_registration(alone))
    path = _repo(tmp_path)
    record = committed(read_registration(path)).record
    head = _git(path.parent, "rev-parse", "HEAD")
    assert record == {
        "file": "docs/confirm/plan.yaml",
        "sha256": read_registration(path).sha256,
        "plan_commit": head,
        "commit": head,
    }
    path.write_text(
        path.read_text(encoding="utf-8").replace("episodes: 30", "episodes: 40"), encoding="utf-8"
    )
    with pytest.raises(ConfigError, match="differs from its committed version"):
        committed(read_registration(path))
    (path.parent / "other.yaml").write_text(yaml.safe_dump(PLAN), encoding="utf-8")
    with pytest.raises(ConfigError, match="not committed"):
        committed(read_registration(path.parent / "other.yaml"))


def test_the_hypotheses_are_tested_as_registered(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    users = rng.normal(20.0, 3.0, size=30)
    numbers = {
        "tabular_joint": users + 2.0 + rng.normal(0, 1, 30),
        "tabular_verbal_only": users + rng.normal(0, 1, 30),
        "tabular_handcoded": users + 2.0 + rng.normal(0, 1, 30),
    }
    registration = read_registration(_repo(tmp_path))
    found = confirm(registration, lambda h: (numbers[h.compare[0]], numbers[h.compare[1]]))
    h1, h2 = found["hypotheses"]["H1"], found["hypotheses"]["H2"]
    joint, verbal, handcoded = numbers.values()
    assert h1["p"] == pytest.approx(stats.ttest_rel(joint, verbal, alternative="greater").pvalue)
    assert h1["p"] == one_sided(joint, verbal, "greater")
    assert h2["p"] == tost_p(joint, handcoded, 8.0)
    assert [h1["p_adjusted"], h2["p_adjusted"]] == holm([h1["p"], h2["p"]])
    assert h1["supported"] == (h1["p_adjusted"] < 0.05) and h1["family"] == "primary"
    tost = compare(joint, handcoded)["tost"]
    assert (tost["p"] < 0.05) == tost["equivalent"] and tost["p"] == h2["p"]
    assert bonferroni([0.01, 0.3, 0.6]) == [0.03, 0.8999999999999999, 1.0]


def test_a_study_runs_its_plan_and_nothing_else(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _repo(tmp_path)
    out = tmp_path / "confirm"
    for extra in (["--seeds", "3"], ["--readings", "default"], ["--no-oracle"], ["--episodes", "30"]):
        assert main(["study", "--plan", str(path), *extra, "--out", str(out)]) == 2
        assert "--plan" in capsys.readouterr().err
    assert not out.exists()
    assert main(["study", "--plan", str(path), "--workers", "1", "--out", str(out)]) == 0
    results = json.loads((out / "study.json").read_text(encoding="utf-8"))
    assert results["plan"]["seeds"] == [5, 6] and results["plan"]["episodes"] == 30
    assert set(results["readings"]["default"]["learners"]) == set(PLAN["run"]["learners"])  # type: ignore[index]
    confirmation = results["confirmation"]
    assert confirmation["record"] == json.loads((out / "registration.json").read_text(encoding="utf-8"))
    assert confirmation["record"]["sha256"] == read_registration(path).sha256
    assert set(confirmation["hypotheses"]) == {"H1", "H2"}
    assert "## Confirmation: a small confirmation" in (out / "study.md").read_text(encoding="utf-8")
    assert "registration" not in json.dumps(results["plan"])
    # resumed, it holds to the plan it started with
    assert main(["study", "--resume", str(out), "--workers", "1"]) == 0
    path.write_text(
        path.read_text(encoding="utf-8").replace("episodes: 30", "episodes: 31"), encoding="utf-8"
    )
    _git(path.parent, "commit", "-q", "-am", "the plan changed after its runs")
    assert main(["study", "--resume", str(out), "--workers", "1"]) == 2
    assert "changed since the study started" in capsys.readouterr().err


def test_an_uncommitted_plan_runs_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _repo(tmp_path)
    path.write_text(path.read_text(encoding="utf-8") + "# an afterthought\n", encoding="utf-8")
    out = tmp_path / "confirm"
    assert main(["study", "--plan", str(path), "--out", str(out)]) == 2
    assert "differs from its committed version" in capsys.readouterr().err
    assert not out.exists()


def test_a_hypothesis_names_what_the_plan_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    plan = json.loads(json.dumps(PLAN))
    plan["hypotheses"]["H1"]["compare"] = ["tabular_joint", "tabular_population"]
    path = _repo(tmp_path, plan)
    assert main(["study", "--plan", str(path), "--out", str(tmp_path / "confirm")]) == 2
    error = capsys.readouterr().err
    assert "hypotheses.H1.compare" in error and "tabular_population" in error


def test_a_study_runs_seeds_never_used_before(tmp_path: Path) -> None:
    """`--seeds 100-101` (as `train --seeds` takes them): those seeds, so each seed's user is the one a
    `train --seed` run of it meets."""
    out = tmp_path / "fresh"
    learners = "tabular_joint,tabular_handcoded"
    args = ["study", "--readings", "default", "--learners", learners, "--no-oracle", "--seeds", "100-101"]
    assert main([*args, "--episodes", "20", "--workers", "1", "--out", str(out)]) == 0
    results = json.loads((out / "study.json").read_text(encoding="utf-8"))
    assert results["plan"]["seeds"] == [100, 101]
    assert sorted(p.name for p in (out / "runs").iterdir()) == [
        f"default__{learner}__{seed}" for learner in sorted(learners.split(",")) for seed in (100, 101)
    ]
    single = tmp_path / "single"
    assert (
        main(["train", "quiz_joint_tabular", "--seed", "101", "--episodes", "20", "--out", str(single)]) == 0
    )
    assert (single / "episodes.csv").read_bytes() == (
        out / "runs" / "default__tabular_joint__101" / "episodes.csv"
    ).read_bytes()


def test_a_hypothesis_without_any_spread_is_not_supported(tmp_path: Path) -> None:
    """Two learners with the same numbers on every seed: no test can say anything, and none is supported."""
    same = np.array([10.0, 12.0, 11.0])
    registration = read_registration(_repo(tmp_path))
    found = confirm(registration, lambda h: (same, same.copy()))
    assert found["hypotheses"]["H1"]["p"] == 1.0 and not found["hypotheses"]["H1"]["supported"]
    json.dumps(found, allow_nan=False)
