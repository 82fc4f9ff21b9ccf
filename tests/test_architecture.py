"""The layers of docs/architecture.md, held against the code: every import of hmarl/ (at the top of a module,
under TYPE_CHECKING or inside a function) goes to its own layer or one below, no modules import each other in
a circle, the command line's help loads a handful of modules, and tabular work never loads torch."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

from hmarl.cli import COMMANDS
from hmarl.paths import CONFIGS, ROOT

LAYERS = (
    (
        "base",
        (
            "errors",
            "files",
            "seeding",
            "random_state",
            "yamlio",
            "reader",
            "paths",
            "version",
            "stats",
            "figures",
        ),
    ),
    ("domain", ("domain",)),
    ("simulation", ("sim",)),
    ("worlds", ("envs", "envs.base", "envs.dialogue", "envs.simulated", "envs.quiz", "envs.bound")),
    ("adapters", ("envs.flat", "envs.torchrl", "envs.pettingzoo")),
    ("executor", ("executor",)),
    ("learners", ("learners",)),
    ("runs", ("runs",)),
    ("experiments", ("experiments",)),
    ("play", ("play",)),
    ("serve", ("serve",)),
    ("cli", ("cli", "__main__")),
    ("api", ("api",)),
)
"""Bottom to top, each with the modules and packages that belong to it (`hmarl` itself, the Python API's door,
is the api's)."""


def layer(module: str) -> int:
    """The rank of the layer a module belongs to: that of its longest matching entry in `LAYERS`."""
    inner = module.removeprefix("hmarl").removeprefix(".")
    if not inner:
        return len(LAYERS) - 1
    found = [
        (len(part), rank)
        for rank, (_, parts) in enumerate(LAYERS)
        for part in parts
        if inner == part or inner.startswith(f"{part}.")
    ]
    assert found, f"{module} belongs to no layer of docs/architecture.md"
    return max(found)[1]


def modules() -> dict[str, Path]:
    found = {}
    for path in sorted((ROOT / "hmarl").rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        found[name] = path
    return found


def imports(name: str, path: Path, known: dict[str, Path]) -> set[str]:
    """The hmarl modules `name` imports, wherever the import stands (a package's `from P import m` is P.m)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names if alias.name.split(".")[0] == "hmarl"}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(
                    [*package.split(".")[: len(package.split(".")) - node.level + 1], base]
                ).strip(".")
            if base.split(".")[0] != "hmarl":
                continue
            inner = {f"{base}.{alias.name}" for alias in node.names if f"{base}.{alias.name}" in known}
            found |= inner
            if len(inner) < len(node.names):  # a name of the module itself, not only its submodules
                found.add(base)
    return {module for module in found if module in known and module != name}


def test_every_import_goes_to_its_own_layer_or_one_below() -> None:
    known = modules()
    upward = [
        f"{name} ({LAYERS[layer(name)][0]}) imports {target} ({LAYERS[layer(target)][0]})"
        for name, path in known.items()
        for target in sorted(imports(name, path, known))
        if layer(target) > layer(name)
    ]
    assert not upward, "arrows back up:\n" + "\n".join(upward)


def test_no_modules_import_each_other_in_a_circle() -> None:
    known = modules()
    graph = {name: imports(name, path, known) for name, path in known.items()}
    circles = []
    state: dict[str, int] = {}
    trail: list[str] = []

    def visit(node: str) -> None:
        state[node] = 1
        trail.append(node)
        for target in sorted(graph[node]):
            if state.get(target) == 1:
                circles.append(" -> ".join([*trail[trail.index(target) :], target]))
            elif target not in state:
                visit(target)
        trail.pop()
        state[node] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name)
    assert not circles, "circles:\n" + "\n".join(circles)


def loaded(code: str) -> list[str]:
    """The modules a fresh interpreter has loaded after running `code`, one per line."""
    script = f"{code}\nimport sys\nprint('-- loaded --', *sorted(sys.modules))"
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=300, cwd=ROOT
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.rpartition("-- loaded --")[2].split()


def test_the_help_loads_few_modules_and_no_torch() -> None:
    found = loaded("from hmarl.cli import main\nmain(['--help'])")
    ours = [name for name in found if name.split(".")[0] == "hmarl"]
    commands = [name for name in ours if name.startswith("hmarl.cli.") and name != "hmarl.cli.common"]
    assert len(ours) - len(commands) <= 6 and len(commands) == len(COMMANDS), ours  # one module per command
    assert "torch" not in found and "numpy" not in found


def test_tabular_training_never_loads_torch(tmp_path: Path) -> None:
    experiment = CONFIGS / "experiments" / "quiz_joint_tabular.yaml"
    for args in (["--episodes", "30"], ["--episodes", "20", "--seeds", "0-1"]):
        out = tmp_path / str(len(args))
        found = loaded(
            f"from hmarl.cli import main\nassert main(['train', {str(experiment)!r}, *{args!r}, '--out', "
            f"{str(out)!r}]) == 0"
        )
        assert "torch" not in found, args
