"""The paper's experiment (section 4, Figure 2): the joint learner against verbal-only and hand-coded gestures.

Each of the three learners of `configs/experiments/` is trained with K seeds (each seed its own simulated user)
in parallel, each run into its own run directory with TensorBoard events and checkpoints: the tabular ones
(quiz_joint_tabular, quiz_verbal_only, quiz_handcoded; Figure 2's settings), the neural ones (the factored
joint network, verbal-only and hand-coded gestures on the same network: quiz_*_neural), or both. From their
episodes.csv files:

- `figure2.png`: the average reward per episode, smoothed, the mean over seeds with a shaded 95 % band, the three
  learners in the manner of Figure 2 (joint: red crossed line; verbal-only: solid blue; hand-coded: dashed green);
- `results.json` and `results.md`: per learner the mean reward over the last 1000 episodes with a 95 % interval
  over seeds (Student's t), each reward component's mean and share, the rounds, correct answers, imitations and
  repeated states per episode; the joint learner's relative gains over the two baselines with 95 % intervals from a
  paired bootstrap over seeds (the seed fixes the user, so the learners meet the same users), beside the paper's
  +27 % and +8 %.

With both kinds of learner, results.json holds one such part per kind (`tabular`, `neural`) and the figure the
six curves.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from hmarl import checkpoints
from hmarl.config import ExperimentConfig, load_experiment
from hmarl.distributed import RayEngine
from hmarl.errors import ConfigError
from hmarl.experiments import Progress, ci95, groups, run_jobs
from hmarl.files import write_json_atomic, write_text_atomic
from hmarl.paths import CONFIGS
from hmarl.runs import count_column
from hmarl.training import seed_run

Kind = Literal["tabular", "neural", "both"]
FAMILIES = {
    "tabular": {
        "joint": "quiz_joint_tabular.yaml",
        "verbal_only": "quiz_verbal_only.yaml",
        "handcoded": "quiz_handcoded.yaml",
    },
    "neural": {
        "joint": "quiz_joint_neural.yaml",
        "verbal_only": "quiz_verbal_only_neural.yaml",
        "handcoded": "quiz_handcoded_neural.yaml",
    },
}
"""The three learners of Figure 2 by the names results.json gives them, and their experiment files, per kind."""
LEARNERS = FAMILIES["tabular"]
PAPER = {"gain_vs_verbal_only": 27.0, "gain_vs_handcoded": 8.0}
"""Section 4: "outperforms its counterparts ... by 27% and 8% in terms of average reward"."""
WINDOW = 1000
"""Section 4: "Results from the last 1000 episodes"."""
_STYLE: dict[str, dict[str, Any]] = {
    "joint": {
        "color": "tab:red",
        "linestyle": "-",
        "marker": "x",
        "label": "joint verbal + non-verbal (learnt)",
    },
    "verbal_only": {"color": "tab:blue", "linestyle": "-", "marker": None, "label": "verbal only (learnt)"},
    "handcoded": {
        "color": "tab:green",
        "linestyle": "--",
        "marker": None,
        "label": "learnt verbal + hand-coded non-verbal",
    },
}
_NEURAL_STYLE = {"linestyle": ":", "marker": "o"}
"""How a neural learner's curve differs from its tabular twin's when both are drawn."""


@dataclass(frozen=True)
class Reproduction:
    out: Path
    results: dict[str, Any]


PLAN = "reproduce_plan.json"
"""What a reproduction was asked to do (learner, episodes, seeds), so that `--resume` continues it as planned."""
_OUTPUTS = ("runs", "figure2.png", "results.json", "results.md", PLAN)


def read_plan(out: Path) -> dict[str, Any]:
    """The plan of the reproduction in `out`, checked, or one line naming what is wrong."""
    file = out / PLAN
    try:
        raw = json.loads(file.read_text(encoding="utf-8"))
        every = raw.get("checkpoint_every")
        plan = {
            "learner": raw["learner"],
            "episodes": int(raw["episodes"]),
            "seeds": int(raw["seeds"]),
            "checkpoint_every": None if every is None else int(every),
        }
    except FileNotFoundError:
        raise ConfigError(str(out), "--resume", f"is not a reproduction (no {PLAN})") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, TypeError, KeyError, ValueError) as error:
        raise ConfigError(str(file), "<file>", f"not a reproduction's plan ({error})") from None
    if plan["learner"] not in ("tabular", "neural", "both") or plan["episodes"] < 1 or plan["seeds"] < 1:
        raise ConfigError(str(file), "<file>", f"not a reproduction's plan: {raw!r}")
    return plan


def reproduce(
    *,
    episodes: int,
    seeds: int,
    workers: int,
    out: Path,
    learner: Kind = "tabular",
    progress: Progress | None = None,
    bootstrap: int = 10_000,
    resume: bool = False,
    force: bool = False,
    ray: RayEngine | None = None,
    checkpoint_every: int | None = None,
) -> Reproduction:
    """Train the three learners of `learner`'s kind (or of both kinds) over `seeds` seeds for `episodes` episodes
    each, K seeds of a learner per worker process (or per Ray task), and write the figure and tables. An `out`
    that holds files is refused unless `resume` (continue the killed reproduction there as it was planned:
    finished runs kept, the others from their checkpoints) or `force` (replace the reproduction there).
    `checkpoint_every` replaces the experiment files' episodes between two checkpoints of a run."""
    started = time.perf_counter()
    if checkpoint_every is not None and checkpoint_every < 1:
        raise ConfigError("command line", "--checkpoint-every", f"must be at least 1, got {checkpoint_every}")
    plan = {"learner": learner, "episodes": episodes, "seeds": seeds, "checkpoint_every": checkpoint_every}
    _take(out, plan, resume=resume, force=force)
    kinds = ["tabular", "neural"] if learner == "both" else [learner]
    configs = {
        kind: {name: _experiment(file, checkpoint_every) for name, file in FAMILIES[kind].items()}
        for kind in kinds
    }
    runs = out / "runs"
    jobs = [
        (config, group, episodes, tuple(str(seed_run(runs, config, seed)) for seed in group))
        for family in configs.values()
        for config in family.values()
        for group in groups(range(seeds), workers)
    ]
    run_jobs(jobs, workers, progress, runs, ray)
    curves = {
        kind: {name: _curves(runs, config, seeds) for name, config in family.items()}
        for kind, family in configs.items()
    }
    parts = {kind: _family(configs[kind], curves[kind], episodes, bootstrap) for kind in kinds}
    common = {"learner": learner, "episodes": episodes, "window": min(WINDOW, episodes), "seeds": seeds}
    results: dict[str, Any] = {**parts[kinds[0]], **common} if len(kinds) == 1 else {**parts, **common}
    _figure(curves, out / "figure2.png", episodes=episodes, seeds=seeds, parts=parts)
    results["wall_seconds"] = time.perf_counter() - started
    write_json_atomic(out / "results.json", results)
    write_text_atomic(out / "results.md", _markdown(results, parts))
    return Reproduction(out=out, results=results)


def _experiment(file: str, checkpoint_every: int | None) -> ExperimentConfig:
    config = load_experiment(CONFIGS / "experiments" / file)
    if checkpoint_every is None:
        return config
    return dataclasses.replace(
        config, train=dataclasses.replace(config.train, checkpoint_every=checkpoint_every)
    )


def _take(out: Path, plan: dict[str, Any], *, resume: bool, force: bool) -> None:
    """Make `out` the reproduction's directory: refuse one that holds files, unless resumed (then as planned) or
    forced (then only a reproduction's own files are removed)."""
    if resume and force:
        raise ConfigError("command line", "--resume/--force", "give one of them, not both")
    if resume:
        saved = read_plan(out)
        if saved != plan:
            raise ConfigError(
                str(out / PLAN), "<file>", f"planned as {saved}, not {plan}: resume it as it is"
            )
        return
    if out.exists() and not out.is_dir():
        raise ConfigError(str(out), "--out", "is a file, not a directory")
    if out.is_dir() and any(out.iterdir()):
        if not force:
            raise ConfigError(
                str(out), "--out", "already holds files: continue that reproduction with --resume DIR, or "
                "replace it with --force",
            )  # fmt: skip
        others = sorted(path.name for path in out.iterdir() if path.name not in _OUTPUTS)
        if not (out / PLAN).is_file() or others:
            raise ConfigError(
                str(out), "--force", "is not a reproduction's directory, not replaced"
                + (f" (it holds {', '.join(others[:3])})" if others else f" (no {PLAN})"),
            )  # fmt: skip
        for name in _OUTPUTS:
            path = out / name
            if path.is_dir():
                shutil.rmtree(path)
            else:
                path.unlink(missing_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / PLAN, plan)


def episodes_done(out: Path) -> int:
    """Episodes the reproduction's runs in `out` have done by their last checkpoints (a resumed one's progress)."""
    runs = out / "runs"
    found = (
        (checkpoints.latest_episode(run) for run in runs.iterdir() if run.is_dir()) if runs.is_dir() else ()
    )
    return sum(done or 0 for done in found)


def _family(
    configs: dict[str, ExperimentConfig],
    curves: dict[str, list[dict[str, np.ndarray]]],
    episodes: int,
    bootstrap: int,
) -> dict[str, Any]:
    """One kind's three learners: their means, intervals, components and dialogues, and the joint learner's
    gains over the two baselines."""
    window = min(WINDOW, episodes)
    part: dict[str, Any] = {"learners": {}}
    finals: dict[str, np.ndarray] = {}
    for name, config in configs.items():
        rewards = np.array([c["reward"] for c in curves[name]])
        finals[name] = rewards[:, -window:].mean(axis=1)
        part["learners"][name] = {
            "experiment": config.name,
            "mean_last_1000": float(finals[name].mean()),
            "ci95": ci95(list(finals[name])),
            "seeds": [float(v) for v in finals[name]],
            "components": components(curves[name], window),
            "per_episode": per_episode(curves[name], window),
        }
    for baseline in ("verbal_only", "handcoded"):
        part[f"gain_vs_{baseline}"] = paired_gain(finals["joint"], finals[baseline], bootstrap)
        part[f"gain_vs_{baseline}"]["paper"] = PAPER[f"gain_vs_{baseline}"]
    part["settings"] = _settings(configs["joint"])
    return part


def _curves(runs: Path, config: ExperimentConfig, seeds: int) -> list[dict[str, np.ndarray]]:
    """Each seed's episodes.csv, as one array per column."""
    return [read_episodes(runs / f"{config.name}__{config.agent.kind}__{seed}") for seed in range(seeds)]


def read_episodes(run: Path) -> dict[str, np.ndarray]:
    """A run's episodes.csv, as one array per column."""
    with (run / "episodes.csv").open(encoding="utf-8", newline="") as stream:
        rows = list(csv.DictReader(stream))
    return {key: np.array([float(row[key]) for row in rows]) for key in rows[0]}


COMPONENTS = ("correct_answer", "terminal", "repeated_state", "imitation")


def components(curves: list[dict[str, np.ndarray]], window: int) -> dict[str, dict[str, float]]:
    """Each reward component's mean per episode over the last episodes (mean over seeds), and its share of the
    reward's parts in absolute value."""
    means = {name: float(np.mean([c[name][-window:].mean() for c in curves])) for name in COMPONENTS}
    scale = sum(abs(v) for v in means.values()) or 1.0
    return {name: {"mean": value, "share": abs(value) / scale} for name, value in means.items()}


def per_episode(curves: list[dict[str, np.ndarray]], window: int) -> dict[str, float]:
    """How the dialogues went over the last episodes: exchanges, rounds finished, correct answers, imitations,
    repeated states, truncations (means per episode over seeds)."""
    columns = {"length": "length", "rounds_completed": count_column("terminal"), "truncated": "truncated"}
    columns.update(
        {count_column(name): count_column(name) for name in ("correct_answer", "imitation", "repeated_state")}
    )
    return {
        label: float(np.mean([c[key][-window:].mean() for c in curves])) for label, key in columns.items()
    }


def paired_gain(joint: np.ndarray, baseline: np.ndarray, samples: int) -> dict[str, Any]:
    """The relative gain 100 (J - B) / |B| of the mean rewards, and its 95 % paired-bootstrap interval: seeds are
    resampled with replacement, the same seeds for both learners. Every comparison draws the same resamples, so
    an interval depends only on the two learners' runs, not on what else was compared before it (`hmarl
    reproduce` and `hmarl study` give one interval for the same runs, and studies merge)."""
    rng = np.random.default_rng(0)
    value = 100.0 * (joint.mean() - baseline.mean()) / abs(baseline.mean())
    if len(joint) < 2:
        return {"value": float(value), "ci95": None, "interval": None}
    picks = rng.integers(len(joint), size=(samples, len(joint)))
    resampled = (
        100.0
        * (joint[picks].mean(axis=1) - baseline[picks].mean(axis=1))
        / np.abs(baseline[picks].mean(axis=1))
    )
    low, high = np.percentile(resampled, [2.5, 97.5])
    return {"value": float(value), "ci95": float((high - low) / 2), "interval": [float(low), float(high)]}


def _settings(config: ExperimentConfig) -> dict[str, Any]:
    """The learner's settings that the figure's caption and the table's footnote state."""
    if config.agent.kind == "neural":
        neural = config.agent.neural
        clock = "transitions" if neural.update_clock == "transitions" else "primitive steps"
        return {
            "text": f"per subtask a {neural.head} network, hidden {list(neural.hidden)}, {neural.optimizer} at lr = "
            f"{neural.lr:g}, batch {neural.batch_size}, an update every {neural.update_every} {clock}, "
            f"gamma = {neural.gamma}, epsilon = {neural.epsilon}",
            "gamma": neural.gamma,
            "epsilon": neural.epsilon,
            "users": config.env.users,
        }
    tabular = config.agent.tabular
    alpha = f"{tabular.alpha_scale:g} / ({tabular.alpha_scale:g} + tau), tau = {tabular.alpha_schedule}"
    return {
        "text": f"alpha = {alpha}, gamma = {tabular.gamma}, epsilon-greedy with epsilon = {tabular.epsilon}, "
        f"initial Q-values = {tabular.initial_q}",
        "alpha": alpha,
        "gamma": tabular.gamma,
        "epsilon": tabular.epsilon,
        "initial_q": tabular.initial_q,
        "users": config.env.users,
    }


def _smooth(values: np.ndarray, width: int) -> np.ndarray:
    """The mean of each episode's trailing `width` episodes (fewer at the start)."""
    sums = np.cumsum(np.concatenate([[0.0], values]))
    ends = np.arange(1, len(values) + 1)
    starts = np.maximum(ends - width, 0)
    smoothed: np.ndarray = (sums[ends] - sums[starts]) / (ends - starts)
    return smoothed


def _figure(
    curves: dict[str, dict[str, list[dict[str, np.ndarray]]]],
    path: Path,
    *,
    episodes: int,
    seeds: int,
    parts: dict[str, dict[str, Any]],
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    width = max(1, min(WINDOW // 5, episodes // 20))
    figure, axes = plt.subplots(figsize=(8, 5), dpi=120)
    x = np.arange(1, episodes + 1)
    settled: list[float] = []
    both = len(curves) > 1
    for kind, family in curves.items():
        for name, runs in family.items():
            smoothed = np.array([_smooth(c["reward"], width) for c in runs])
            mean = smoothed.mean(axis=0)
            style = {**_STYLE[name], **(_NEURAL_STYLE if both and kind == "neural" else {})}
            label = f"{kind}: {style['label']}" if both else style["label"]
            if len(runs) > 1:
                spread = 1.96 * smoothed.std(axis=0, ddof=1) / math.sqrt(len(runs))
                axes.fill_between(
                    x, mean - spread, mean + spread, color=style["color"], alpha=0.18, linewidth=0
                )
            axes.plot(
                x, mean, color=style["color"], linestyle=style["linestyle"], marker=style["marker"],
                markevery=max(1, episodes // 12), label=label, linewidth=1.6, markersize=4,
            )  # fmt: skip
            settled += list(mean[len(mean) // 20 :])
    if settled:  # the first episodes' rewards (far below) would flatten the curves that matter
        low, high = min(settled), max(settled)
        margin = max(2.0, 0.25 * (high - low))
        axes.set_ylim(low - 2 * margin, high + margin)
    axes.set_xlabel("Episodes")
    axes.set_ylabel(f"Average reward (trailing mean of {width} episodes)")
    kinds = " and ".join(curves)
    runs_text = "run" if seeds == 1 else "runs"
    axes.set_title(f"Average reward of joint action learners, {kinds} ({seeds} {runs_text} each)")
    axes.legend(loc="lower right", fontsize=7 if both else 9)
    axes.grid(alpha=0.3)
    settings = "; ".join(f"{kind}: {part['settings']['text']}" for kind, part in parts.items())
    caption = (
        f"Settings: {settings}. The band is the 95 % interval of the mean over {seeds} seeds, each seed its own "
        "simulated user."
    )
    figure.text(0.01, 0.01, caption, fontsize=7, wrap=True, va="bottom")
    figure.subplots_adjust(bottom=0.2)
    temporary = path.with_name(f".{path.name}.tmp.png")
    figure.savefig(temporary)
    plt.close(figure)
    temporary.replace(path)


def _markdown(results: dict[str, Any], parts: dict[str, dict[str, Any]]) -> str:
    lines = [f"# The paper's experiment: {results['seeds']} seeds x {results['episodes']} episodes", ""]
    for kind, part in parts.items():
        lines += _family_markdown(kind if len(parts) > 1 else None, part, results["window"])
    lines += [f"{results['wall_seconds']:.0f} s.", ""]
    return "\n".join(lines)


def _family_markdown(kind: str | None, part: dict[str, Any], window: int) -> list[str]:
    lines = [f"## The {kind} learners", ""] if kind is not None else []
    lines += [
        f"Mean reward over the last {window} episodes (95 % interval over seeds):",
        "",
        "| learner | mean reward | 95 % CI | correct answers | rounds finished | imitations | repeated states | exchanges |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, learner in part["learners"].items():
        each = learner["per_episode"]
        spread = f"+- {learner['ci95']:.2f}" if learner["ci95"] is not None else "(one seed)"
        lines.append(
            f"| {name} | {learner['mean_last_1000']:.2f} | {spread} | {each['correct_answers']:.2f} | "
            f"{each['rounds_completed']:.2f} | {each['imitations']:.2f} | {each['repeated_states']:.2f} | "
            f"{each['length']:.1f} |"
        )
    lines += [
        "",
        "| joint learner's gain | measured | 95 % CI (paired bootstrap) | paper |",
        "|---|---|---|---|",
    ]
    for baseline in ("verbal_only", "handcoded"):
        gain = part[f"gain_vs_{baseline}"]
        interval = (
            ""
            if gain["interval"] is None
            else f"{gain['interval'][0]:+.1f} % to {gain['interval'][1]:+.1f} %"
        )
        lines.append(f"| over {baseline} | {gain['value']:+.1f} % | {interval} | +{gain['paper']:.0f} % |")
    lines += [
        "",
        "Reward per episode by component (mean; share of the parts' absolute sum):",
        "",
        "| learner | " + " | ".join(COMPONENTS) + " |",
        "|---|" + "---|" * len(COMPONENTS),
    ]
    for name, learner in part["learners"].items():
        components = learner["components"]
        lines.append(
            f"| {name} | "
            + " | ".join(f"{components[c]['mean']:+.2f} ({components[c]['share']:.0%})" for c in COMPONENTS)
            + " |"
        )
    lines += ["", f"Settings: {part['settings']['text']}.", ""]
    return lines
