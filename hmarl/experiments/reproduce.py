"""The paper's experiment (section 4, Figure 2): the joint learner against verbal-only and hand-coded
gestures.

Each of the three learners of `configs/experiments/` is trained with K seeds (each seed its own simulated
user) in parallel, each run into its own run directory with TensorBoard events and checkpoints: the tabular
ones (quiz_joint_tabular, quiz_verbal_only, quiz_handcoded; Figure 2's settings), the neural ones (the
factored joint network, verbal-only and hand-coded gestures on the same network: quiz_*_neural), or both. From
their episodes.csv files:

- `figure2.png`: the average reward per episode, smoothed, the mean over seeds with a shaded 95 % band, the
  three learners in the manner of Figure 2 (joint: red crossed line; verbal-only: solid blue; hand-coded:
  dashed green);
- `results.json` and `results.md`: per learner the mean reward over the last 1000 episodes with a 95 %
  interval over seeds (Student's t), each reward component's mean and share, the rounds, correct answers,
  imitations and repeated states per episode; the joint learner's relative gains over the two baselines with
  95 % intervals from a paired bootstrap over seeds (the seed fixes the user, so the learners meet the same
  users), beside the paper's +27 % and +8 %.

With both kinds of learner, results.json holds one such part per kind (`tabular`, `neural`) and the figure the
six curves.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from hmarl.errors import ConfigError
from hmarl.experiments import engine
from hmarl.experiments.cluster import RayEngine
from hmarl.experiments.engine import Advance
from hmarl.experiments.plan import Plan
from hmarl.experiments.report import component_cells, component_names, spread_text
from hmarl.experiments.summary import Curves, final_means, learner_summary
from hmarl.figures import pyplot, save_figure
from hmarl.files import write_json_atomic, write_text_atomic
from hmarl.markdown import table
from hmarl.paths import CONFIGS
from hmarl.reader import Settings, setting
from hmarl.runs.config import ExperimentConfig, load_experiment
from hmarl.runs.directory import run_label
from hmarl.runs.plan_file import PlanFile
from hmarl.stats import RESAMPLES, WINDOW, ci95_columns, paired_gain

Kind = Literal["tabular", "neural", "both"]
FAMILIES = {
    "tabular": {"joint": "quiz_joint_tabular.yaml", "verbal_only": "quiz_verbal_only.yaml",
                "handcoded": "quiz_handcoded.yaml"},
    "neural": {"joint": "quiz_joint_neural.yaml", "verbal_only": "quiz_verbal_only_neural.yaml",
               "handcoded": "quiz_handcoded_neural.yaml"},
}  # fmt: skip
"""The three learners of Figure 2 by the names results.json gives them, and their experiment files, per kind.
"""
LEARNERS = FAMILIES["tabular"]
PAPER = {"gain_vs_verbal_only": 27.0, "gain_vs_handcoded": 8.0}
"""Section 4: "outperforms its counterparts ... by 27% and 8% in terms of average reward"."""
_STYLE: dict[str, dict[str, Any]] = {
    "joint": {"color": "tab:red", "linestyle": "-", "marker": "x",
              "label": "joint verbal + non-verbal (learnt)"},
    "verbal_only": {"color": "tab:blue", "linestyle": "-", "marker": None, "label": "verbal only (learnt)"},
    "handcoded": {"color": "tab:green", "linestyle": "--", "marker": None,
                  "label": "learnt verbal + hand-coded non-verbal"},
}  # fmt: skip
_NEURAL_STYLE = {"linestyle": ":", "marker": "o"}
"""How a neural learner's curve differs from its tabular twin's when both are drawn."""


@dataclass(frozen=True)
class Reproduction:
    out: Path
    results: dict[str, Any]


@dataclass(frozen=True)
class ReproducePlan(Settings):
    """What a reproduction was asked to do, so that `--resume` continues it as planned."""

    learner: Kind = "tabular"
    """The tabular learners, the neural ones, or both."""
    episodes: int = setting(10_000, low=1)
    seeds: int = setting(10, low=1)
    """Seeds 0..K-1 of each learner."""
    checkpoint_every: int | None = setting(None, low=1)
    """Episodes between two checkpoints of a run (None: the experiment files')."""


PLAN_FILE = PlanFile(
    "reproduce_plan.json",
    "a reproduction",
    ReproducePlan,
    ("runs", "figure2.png", "results.json", "results.md"),
    forced=True,
)
"""What a reproduction was asked to do, so that `--resume` continues it as planned."""


def learners(plan: ReproducePlan) -> dict[str, dict[str, ExperimentConfig]]:
    """Per kind of the plan, its three learners' configurations by their names in results.json."""
    kinds = ["tabular", "neural"] if plan.learner == "both" else [plan.learner]
    return {
        kind: {name: _experiment(file, plan.checkpoint_every) for name, file in FAMILIES[kind].items()}
        for kind in kinds
    }


def runs_of(plan: ReproducePlan, out: Path) -> Plan:
    """The reproduction's runs: each kind's three learners, K seeds each, under `out/runs`."""
    labelled = tuple(
        (run_label(config), config) for family in learners(plan).values() for config in family.values()
    )
    return Plan(out / "runs", labelled, tuple(range(plan.seeds)), plan.episodes)


def reproduce(
    *,
    episodes: int,
    seeds: int,
    workers: int,
    out: Path,
    learner: Kind = "tabular",
    progress: Advance | None = None,
    bootstrap: int = RESAMPLES,
    resume: bool = False,
    force: bool = False,
    ray: RayEngine | None = None,
    checkpoint_every: int | None = None,
) -> Reproduction:
    """Train the three learners of `learner`'s kind (or of both kinds) over `seeds` seeds for `episodes`
    episodes each, K seeds of a learner per worker process (or per Ray task), and write the figure and tables.
    An `out` that holds files is refused unless `resume` (continue the killed reproduction there as it was
    planned: finished runs kept, the others from their checkpoints) or `force` (replace the reproduction
    there). `checkpoint_every` replaces the experiment files' episodes between two checkpoints of a run."""
    started = time.perf_counter()
    if checkpoint_every is not None and checkpoint_every < 1:
        raise ConfigError("command line", "--checkpoint-every", f"must be at least 1, got {checkpoint_every}")
    try:
        plan = ReproducePlan(learner, episodes, seeds, checkpoint_every)
    except ValueError as error:
        raise ConfigError("command line", "--learner/--episodes/--seeds", str(error)) from None
    PLAN_FILE.claim(out, plan, resume=resume, force=force)
    runs = runs_of(plan, out)
    engine.run(runs.jobs(workers), workers, progress, runs.root, ray)
    configs = learners(plan)
    kinds = list(configs)
    curves = {
        kind: {name: runs.curves(run_label(config)) for name, config in family.items()}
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


def _family(
    configs: dict[str, ExperimentConfig], curves: Mapping[str, Curves], episodes: int, bootstrap: int
) -> dict[str, Any]:
    """One kind's three learners: their means, intervals, components and dialogues, and the joint learner's
    gains over the two baselines."""
    window = min(WINDOW, episodes)
    part: dict[str, Any] = {"learners": {}}
    finals: dict[str, np.ndarray] = {}
    for name, config in configs.items():
        finals[name] = final_means(curves[name], window)
        summary = learner_summary(curves[name], window)
        part["learners"][name] = {"experiment": config.name, "mean_last_1000": summary.pop("mean"), **summary}
    for baseline in ("verbal_only", "handcoded"):
        part[f"gain_vs_{baseline}"] = paired_gain(finals["joint"], finals[baseline], bootstrap)
        part[f"gain_vs_{baseline}"]["paper"] = PAPER[f"gain_vs_{baseline}"]
    part["settings"] = _settings(configs["joint"])
    return part


def _settings(config: ExperimentConfig) -> dict[str, Any]:
    """The learner's settings that the figure's caption and the table's footnote state."""
    if config.agent.kind == "neural":
        neural = config.agent.neural
        clock = "transitions" if neural.update_clock == "transitions" else "primitive steps"
        return {
            "text": f"per subtask a {neural.head} network, hidden {list(neural.hidden)}, {neural.optimizer} "
            f"at lr = {neural.lr:g}, batch {neural.batch_size}, an update every {neural.update_every} "
            f"{clock}, gamma = {neural.gamma}, epsilon = {neural.epsilon}",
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
    curves: Mapping[str, Mapping[str, Curves]],
    path: Path,
    *,
    episodes: int,
    seeds: int,
    parts: dict[str, dict[str, Any]],
) -> None:
    plt = pyplot()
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
                spread = ci95_columns(smoothed)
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
        f"Settings: {settings}. The band is the 95 % interval of the mean over {seeds} seeds, each seed its "
        "own simulated user."
    )
    figure.text(0.01, 0.01, caption, fontsize=7, wrap=True, va="bottom")
    figure.subplots_adjust(bottom=0.2)
    save_figure(figure, path)


def _markdown(results: dict[str, Any], parts: dict[str, dict[str, Any]]) -> str:
    lines = [f"# The paper's experiment: {results['seeds']} seeds x {results['episodes']} episodes", ""]
    for kind, part in parts.items():
        lines += _family_markdown(kind if len(parts) > 1 else None, part, results["window"])
    lines += [f"{results['wall_seconds']:.0f} s.", ""]
    return "\n".join(lines)


def _family_markdown(kind: str | None, part: dict[str, Any], window: int) -> list[str]:
    lines = [f"## The {kind} learners", ""] if kind is not None else []
    lines += [f"Mean reward over the last {window} episodes (95 % interval over seeds):", ""]
    header = ["learner", "mean reward", "95 % CI", "correct answers", "rounds finished", "imitations"]
    lines += table(
        [*header, "repeated states", "exchanges"],
        (
            [
                name,
                f"{learner['mean_last_1000']:.2f}",
                spread_text(learner["ci95"]),
                *(f"{learner['per_episode'][key]:.2f}" for key in _PER_EPISODE),
                f"{learner['per_episode']['length']:.1f}",
            ]
            for name, learner in part["learners"].items()
        ),
    )
    gains = []
    for baseline in ("verbal_only", "handcoded"):
        gain = part[f"gain_vs_{baseline}"]
        low_high = gain["interval"]
        interval = "" if low_high is None else f"{low_high[0]:+.1f} % to {low_high[1]:+.1f} %"
        gains.append([f"over {baseline}", f"{gain['value']:+.1f} %", interval, f"+{gain['paper']:.0f} %"])
    lines += ["", *table(["joint learner's gain", "measured", "95 % CI (paired bootstrap)", "paper"], gains)]
    names = component_names(part["learners"])
    lines += ["", "Reward per episode by component (mean; share of the parts' absolute sum):", ""]
    lines += table(
        ["learner", *names],
        (
            [name, *component_cells(learner["components"], names, shares=True)]
            for name, learner in part["learners"].items()
        ),
    )
    lines += ["", f"Settings: {part['settings']['text']}.", ""]
    return lines


_PER_EPISODE = ("correct_answers", "rounds_completed", "imitations", "repeated_states")
"""results.md's columns of how the dialogues went, per episode."""
