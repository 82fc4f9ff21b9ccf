"""The layers of docs/architecture.md, held against the code: the page names every module of hmarl/ in one
layer and each layer's imports; every import of hmarl/ (at the top of a module, under TYPE_CHECKING or inside
a function) goes to its own layer or one the page puts below it, no modules import each other in a circle, the
command line's help loads a handful of modules, and tabular work never loads torch."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

from hmarl.cli import COMMANDS
from hmarl.paths import CONFIGS, ROOT

PAGE = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")


def page_layers() -> dict[str, tuple[set[str], list[str]]]:
    """Each layer of the page (`## name`): the layers its `Imports:` line names, and the files of hmarl/ its
    table's first column names, in the page's order."""
    layers: dict[str, tuple[set[str], list[str]]] = {}
    for section in re.split(r"^## ", PAGE, flags=re.M)[1:]:
        name, body = section.split("\n", 1)
        imports = re.search(r"^Imports: (.+)\.$", body, flags=re.M)
        assert imports is not None, f"the layer {name} says what it imports"
        below = set() if imports.group(1) == "nothing of hmarl" else set(imports.group(1).split(", "))
        files = re.findall(r"^\| `([^`]+\.py)` \|", body, flags=re.M)
        layers[name.strip()] = (below, files)
    return layers


def layer_of() -> dict[str, str]:
    """Each module of hmarl/ (`hmarl.domain.loader`; a package's `__init__` as the package) by its layer."""
    found: dict[str, str] = {}
    for name, (_, files) in page_layers().items():
        for file in files:
            parts = Path(file).with_suffix("").parts
            module = ".".join(("hmarl", *(parts[:-1] if parts[-1] == "__init__" else parts)))
            assert module not in found, f"{file} is in two layers of docs/architecture.md"
            found[module] = name
    return found


def reachable(name: str, layers: dict[str, tuple[set[str], list[str]]]) -> set[str]:
    """The layers `name` may import: itself, and those its `Imports:` names, and theirs, down to the base."""
    seen, waiting = {name}, [name]
    while waiting:
        for below in layers[waiting.pop()][0]:
            assert below in layers, f"{below} is not a layer of docs/architecture.md"
            if below not in seen:
                seen.add(below)
                waiting.append(below)
    return seen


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


def test_the_page_names_every_module_in_one_layer() -> None:
    named, known = set(layer_of()), set(modules())
    assert named - known == set(), "docs/architecture.md names modules that are not there"
    assert known - named == set(), "docs/architecture.md does not name these modules"


def test_every_import_goes_to_its_own_layer_or_one_below() -> None:
    known, layers, where = modules(), page_layers(), layer_of()
    upward = [
        f"{name} ({where[name]}) imports {target} ({where[target]})"
        for name, path in known.items()
        for target in sorted(imports(name, path, known))
        if where[target] not in reachable(where[name], layers)
    ]
    assert not upward, "arrows that the page does not draw:\n" + "\n".join(upward)


def test_play_and_experiments_sit_beside_each_other_and_the_adapters_aside() -> None:
    """As the page draws it: neither of play and experiments reaches the other, serve reaches play and not the
    experiments, and nothing below the command line reaches the adapters."""
    layers = page_layers()
    assert "experiments" not in reachable("play", layers) and "play" not in reachable("experiments", layers)
    assert "play" in reachable("serve", layers) and "experiments" not in reachable("serve", layers)
    assert all(
        "adapters" not in reachable(name, layers) for name in layers if name not in ("adapters", "cli", "api")
    )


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
