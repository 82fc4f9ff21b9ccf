"""What the commands share: argparse made to report like every other input mistake, and progress on stderr."""

from __future__ import annotations

import argparse
import os
import sys
import textwrap
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

from hmarl.errors import ConfigError

Commands = Any
"""argparse's subparsers action (its class is private), to which each command adds its parser."""

STATUS_SECONDS = float(os.environ.get("HMARL_STATUS_SECONDS", "15"))
"""Seconds between two status lines when stderr is not a terminal (a pipe, a log file, nohup)."""


class Parser(argparse.ArgumentParser):
    """argparse, but a usage mistake is one line and exit code 2, like every other input mistake; and a
    description may be a function, called only when the help is shown (so that building the parser imports no
    library code)."""

    describe: Callable[[], str] | None = None

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")

    def format_help(self) -> str:
        if self.describe is not None:
            self.description = self.describe()
        return super().format_help()


class Help(argparse.HelpFormatter):
    """Help that shows each option's default where it has one, and keeps the descriptions' paragraphs.

    As in argparse, a help line is %-formatted (write %% for %); a description is not.
    """

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        flag = action.nargs == 0  # --no-oracle's default True says nothing a reader can use
        if (
            not flag
            and action.default not in (None, False, [], argparse.SUPPRESS)
            and "%(default)" not in text
        ):
            text += " (default: %(default)s)"
        return text

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        paragraphs = text.split("\n\n")
        return "\n\n".join(
            textwrap.indent(p, indent) if p.startswith(EXAMPLES) else
            textwrap.fill(" ".join(p.split()), width, initial_indent=indent, subsequent_indent=indent,
                          break_on_hyphens=False)
            for p in paragraphs
        )  # fmt: skip


EXAMPLES = "Examples:"


def examples_text(examples: Sequence[str]) -> str | None:
    """A help's closing paragraph of example command lines, kept line by line (`Help`)."""
    return "\n".join([EXAMPLES, *(f"  {line}" for line in examples)]) if examples else None


def command(
    commands: Commands,
    name: str,
    *,
    help: str,
    description: str | Callable[[], str],
    examples: Sequence[str] = (),
) -> argparse.ArgumentParser:
    """A command's parser, with the shared help layout and its `examples` (command lines, each shown as
    written, `tests/test_help.py` parses them); a `description` that is a function is called when the help is
    shown."""
    parser: argparse.ArgumentParser = commands.add_parser(
        name,
        help=help,
        description=None if callable(description) else description,
        formatter_class=Help,
        epilog=examples_text(examples),
    )
    if callable(description) and isinstance(parser, Parser):
        parser.describe = description
    return parser


def add_ray(parser: argparse.ArgumentParser) -> None:
    """`--ray [ADDRESS]` and `--ray-storage`: the runs as Ray tasks (docs/cluster.md)."""
    parser.add_argument(
        "--ray", nargs="?", const="", metavar="ADDRESS", help="run the runs as Ray tasks, retried from their "
        "checkpoints when a worker or a node is lost: on the cluster at ADDRESS, or on a Ray started here if "
        "none is given (needs Ray: pip install -e '.[ray]' in a clone; see docs/cluster.md)",
    )  # fmt: skip
    parser.add_argument(
        "--ray-storage",
        choices=("auto", "shared", "driver"),
        default="auto",
        help="with --ray, where the runs are written: shared (every node sees the output directory), driver "
        "(the nodes share no disk: files go back to this machine after each checkpoint), or auto (shared if "
        "the nodes see it)",
    )


def add_plan_flags(
    parser: argparse.ArgumentParser,
    name: str,
    what: str,
    *,
    seeds: int,
    seeds_help: str,
    episodes: int | None = 10_000,
    episodes_help: str = "episodes per run",
    workers: int | None = None,
    checkpoints: bool = True,
) -> None:
    """The flags of a command that runs a plan of runs (`run_plan`): its seeds, episodes and workers (by
    default one per core), the checkpoints' interval, its output directory, `--resume` of the killed `what`,
    and Ray's flags."""
    # None where not given (`run_plan` puts the default in), so that a plan file's command can refuse them
    parser.set_defaults(default_seeds=seeds, default_episodes=episodes)
    parser.add_argument(
        "--seeds",
        type=plan_seeds,
        metavar="K|SPEC",
        help=f"{seeds_help}: K for seeds 0..K-1, or the seeds, e.g. 100-129 or 0,3,7 (default: {seeds})",
    )
    parser.add_argument(
        "--episodes",
        type=int,
        metavar="N",
        help=episodes_help + ("" if episodes is None else f" (default: {episodes})"),
    )
    cores = os.cpu_count() or 1
    parser.add_argument("--workers", type=int, metavar="W", default=workers or cores, help="processes")
    if checkpoints:
        parser.add_argument(
            "--checkpoint-every",
            type=int,
            metavar="N",
            help="episodes between checkpoints of each run (default: the experiment files', 1000)",
        )
    parser.add_argument("--out", metavar="DIR", help=f"output directory (default: runs/{name}__{{time}})")
    parser.add_argument(
        "--resume",
        metavar="DIR",
        help=f"continue the killed {what} in DIR as it was planned: finished runs kept, the others from "
        "their last checkpoints (other flags but --workers and --ray are ignored)",
    )
    add_ray(parser)


def ray_engine(args: argparse.Namespace) -> Any:
    """The `RayEngine` the arguments ask for (Ray checked to be installed), or None: the process pool."""
    if args.ray is None:
        if args.ray_storage != "auto":
            raise ConfigError("command line", "--ray-storage", "applies to --ray runs only: give --ray too")
        return None
    from hmarl.experiments.cluster import RayEngine, import_ray

    import_ray()
    return RayEngine(address=args.ray or None, storage=args.ray_storage)


def run_plan(
    args: argparse.Namespace,
    *,
    name: str,
    plan_file: Any,
    new: Callable[[], Any],
    runs_of: Callable[[Any, Path], Any],
    execute: Callable[[Any, Path, Callable[[int], None], Any], Any],
) -> tuple[Path, Any] | None:
    """What `compare`, `reproduce` and `study` share: the plan read from `--resume DIR` (`plan_file`, a
    `PlanFile`) or made anew (`new`, once the counts asked are checked), its output directory (`--out`, or
    `runs/{name}__{time}`), its runs (`runs_of`) trained by `execute(plan, out, advance, ray)` over
    `--workers` processes or `--ray` with one progress display; the directory and what `execute` returned, or
    None where Ctrl-C stopped them (with the line that says how to go on)."""
    from hmarl.errors import Stopped
    from hmarl.runs.directory import stamped

    at_least(args.workers, 1, "--workers")
    ray = ray_engine(args)
    if args.resume:
        out = Path(args.resume)
        plan = plan_file.read(out)
    else:
        args.seeds = args.seeds or tuple(range(args.default_seeds))
        args.episodes = args.default_episodes if args.episodes is None else args.episodes
        for flag in ("episodes", "checkpoint_every"):
            at_least(getattr(args, flag, None), 1, "--" + flag.replace("_", "-"))
        plan = new()  # checked before a default directory is made for it: a refused plan leaves none
        out = Path(args.out or stamped(name))
    runs = runs_of(plan, out)
    try:
        with Progress(name, total=runs.total(), initial=runs.done() if args.resume else 0) as progress:
            return out, execute(plan, out, progress.advance, ray)
    except Stopped:
        print(f"hmarl {name}: stopped; continue it with: hmarl {name} --resume {out}", file=sys.stderr)
        return None


def parse_seeds(spec: str) -> list[int]:
    """`hmarl.seeding.parse_seeds`, its mistake named as the `--seeds` flag's."""
    from hmarl.seeding import parse_seeds as parsed

    try:
        return parsed(spec)
    except ValueError as error:
        raise ConfigError("command line", "--seeds", str(error)) from None


def plan_seeds(spec: str) -> tuple[int, ...]:
    """A plan's `--seeds`: a count K (seeds 0..K-1, at least 1), or seeds as `parse_seeds` reads them:
    `100-129`, `0,3,7`."""
    try:
        if spec.strip().isdigit():
            at_least(int(spec), 1, "--seeds")
            return tuple(range(int(spec)))
        return tuple(parse_seeds(spec))
    except ConfigError as error:  # argparse shows only this kind's message
        raise argparse.ArgumentTypeError(error.message) from None


def at_least(value: int | None, minimum: int, flag: str) -> None:
    if value is not None and value < minimum:
        raise ConfigError("command line", flag, f"expected a whole number of at least {minimum}, got {value}")


class Progress:
    """Progress of a long command on stderr.

    On a terminal, a tqdm bar (episodes, rate, recent mean reward). Elsewhere (`make run | tee log`, CI,
    nohup) one plain line every `STATUS_SECONDS` from a timer thread, so that a log shows what runs even while
    episodes are slow: what, how far, the rate and the time left.
    """

    def __init__(self, what: str, *, total: int, initial: int = 0) -> None:
        self.what = what
        self.total = total
        self.done = initial
        self._initial = initial
        self._rewards: list[float] = []
        self._started = time.perf_counter()
        self._bar: Any = None
        self._stop = threading.Event()
        self._lock = threading.Lock()
        if sys.stderr.isatty():
            from tqdm import tqdm

            self._bar = tqdm(
                total=total or None,
                initial=initial,
                desc=what,
                unit="ep",
                file=sys.stderr,
                dynamic_ncols=True,
            )
        else:
            threading.Thread(target=self._report, name="hmarl-status", daemon=True).start()

    def start(self, done: int, total: int) -> None:
        """The run's real position once it is known (a resumed run: the checkpoint's episode and its plan)."""
        with self._lock:
            self.done = self._initial = done
            self.total = total
            self._started = time.perf_counter()
        if self._bar is not None:
            self._bar.reset(total=total)
            self._bar.update(done)

    def episode(self, done: int, stats: Any) -> None:
        """After one episode of one run: `done` episodes of it are finished."""
        with self._lock:
            self.done = done
            self._rewards.append(stats.reward)
            del self._rewards[:-100]
        if self._bar is not None:
            self._bar.update(1)
            if done % 20 == 0:
                recent = self._rewards  # the summary at the end says its own window
                self._bar.set_postfix_str(
                    f"mean reward of the last {len(recent)} {sum(recent) / len(recent):.1f}", refresh=False
                )

    def advance(self, episodes: int) -> None:
        """`episodes` more finished, by whichever worker."""
        with self._lock:
            self.done += episodes
        if self._bar is not None:
            self._bar.update(episodes)

    def line(self) -> str:
        """The status line: `train quiz_joint_tabular: 1234/10000 episodes (12 %), 410 episodes/s, 21 s
        left`."""
        with self._lock:
            done, total, recent = self.done, self.total, list(self._rewards)
            seconds = time.perf_counter() - self._started
        rate = (done - self._initial) / seconds if seconds > 0 else 0.0
        parts = [f"{done}/{total} episodes ({100 * done / total:.0f} %)" if total else f"{done} episodes"]
        parts.append(f"{rate:.1f} episodes/s")
        if total and rate > 0:
            parts.append(f"about {_duration((total - done) / rate)} left")
        if recent:
            parts.append(f"mean reward of the last {len(recent)} {sum(recent) / len(recent):.2f}")
        return f"{self.what}: " + ", ".join(parts)

    def _report(self) -> None:
        while not self._stop.wait(STATUS_SECONDS):
            print(self.line(), file=sys.stderr, flush=True)

    def close(self) -> None:
        self._stop.set()
        if self._bar is not None:
            self._bar.close()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"
