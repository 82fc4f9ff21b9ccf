"""docs/your-own-domain.md, run as written: its files written and edited, its commands run in an empty
directory, their output compared with the document's (times aside).

`python -m tests.test_tutorial` writes the outputs into the document (after a change that moves them)."""

from __future__ import annotations

import contextlib
import io
import os
import re
import shlex
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml

from hmarl.cli import main
from hmarl.paths import PACKAGE
from tests.person_script import Stdin

DOCUMENT = PACKAGE.parent / "docs" / "your-own-domain.md"
_BLOCK = re.compile(
    r"(?:<!-- (?P<what>file|merge|python)(?:: (?P<path>\S+))? -->\n)?```(?P<kind>\w+)\n(?P<body>.*?)```", re.S
)
_TIME = re.compile(r"\b\d+(?:\.\d+)? s\b")


def _merge(into: dict[str, Any], edit: dict[str, Any]) -> None:
    """The edit's keys replace the file's, one level down (a row of a table, a gesture of a mapping)."""
    for key, value in edit.items():
        if isinstance(value, dict) and isinstance(into.get(key), dict):
            into[key].update(value)
        else:
            into[key] = value


def _command(line: str) -> tuple[list[str], bytes]:
    """`hmarl ARGS` or `printf 'TEXT' | hmarl ARGS`: the arguments and the standard input."""
    stdin = b""
    if line.startswith("printf "):
        printf, line = line.split(" | ", 1)
        stdin = shlex.split(printf)[1].encode().decode("unicode_escape").encode()
    words = shlex.split(line)
    assert words[0] == "hmarl", line
    return words[1:], stdin


def _run(arguments: list[str], stdin: bytes) -> str:
    """What `hmarl ARGUMENTS` prints on standard output (and, with `hmarl: error:`, on standard error)."""
    out, err = io.StringIO(), io.StringIO()
    saved = sys.stdin
    if stdin:  # only then: a process pool's workers (compare) close what they inherit as stdin
        sys.stdin = Stdin(io.BytesIO(stdin))  # type: ignore[arg-type]
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            main(arguments)
    finally:
        sys.stdin = saved
    errors = [line for line in err.getvalue().splitlines() if line.startswith("hmarl: error:")]
    return out.getvalue() + "".join(f"{line}\n" for line in errors)


def steps(text: str) -> Iterator[tuple[str, str, str]]:
    """Run the document's blocks in order in the current directory: for every command and Python block, the
    document's output and the real one."""
    for block in _BLOCK.finditer(text):
        what, path, kind, body = block["what"], block["path"], block["kind"], block["body"]
        if what == "file":
            Path(path).write_text(body, encoding="utf-8")
        elif what == "merge":
            data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
            _merge(data, yaml.safe_load(body))
            Path(path).write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
        elif what == "python":
            after = _BLOCK.search(text, block.end())
            assert after is not None and after["kind"] == "text"
            out = io.StringIO()
            with contextlib.redirect_stdout(out):
                exec(compile(body, "docs/your-own-domain.md", "exec"), {})
            yield "python", after["body"], out.getvalue()
        elif kind == "console":
            for command in re.split(r"^\$ ", body, flags=re.M)[1:]:
                line, _, shown = command.partition("\n")
                yield line, shown, _run(*_command(line))


@contextlib.contextmanager
def _inside(directory: Path) -> Iterator[None]:
    before = Path.cwd()
    os.chdir(directory)
    try:
        yield
    finally:
        os.chdir(before)


def test_the_tutorial_runs_as_written(tmp_path: Path) -> None:
    text = DOCUMENT.read_text(encoding="utf-8")
    ran = 0
    with _inside(tmp_path):
        for command, shown, printed in steps(text):
            assert _TIME.sub("N s", printed) == _TIME.sub("N s", shown), command
            ran += 1
    assert ran >= 9
    assert "correct_answer" not in text


def fill() -> None:
    """Write every command's real output into the document."""
    text = DOCUMENT.read_text(encoding="utf-8")
    outputs: dict[str, str] = {}
    with tempfile.TemporaryDirectory() as directory, _inside(Path(directory)):
        for command, _, printed in steps(text):
            outputs[command] = printed

    def console(block: re.Match[str]) -> str:
        if block["kind"] == "console":
            commands = [c.partition("\n")[0] for c in re.split(r"^\$ ", block["body"], flags=re.M)[1:]]
            return "```console\n" + "".join(f"$ {c}\n{outputs[c]}" for c in commands) + "```"
        return block.group(0)

    text = _BLOCK.sub(console, text)
    text = re.sub(
        r"(<!-- python -->\n```python\n.*?```\n\nprints\n\n```text\n).*?```",
        lambda m: m.group(1) + outputs["python"] + "```",
        text,
        flags=re.S,
    )
    DOCUMENT.write_text(text, encoding="utf-8")


if __name__ == "__main__":
    fill()
