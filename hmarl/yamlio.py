"""Reading YAML for domains and configurations: strict about duplicates, literal about `yes` and `no`.

PyYAML's safe loader silently keeps the last of two equal keys and reads `yes`, `no`, `on` and `off` as
booleans. In a dialogue domain `yes` and `no` are values (`Confirmed: yes`), and a duplicated action is a
mistake to report, so this loader keeps them as strings and refuses duplicate keys. It reads numbers as a
person writes them: `3e-4` and `1e3` too, which YAML 1.1 takes for text.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from hmarl.errors import DomainError


class StrictLoader(yaml.SafeLoader):
    """SafeLoader without YAML 1.1 booleans other than true/false, and with duplicate keys refused."""


StrictLoader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag != "tag:yaml.org,2002:bool"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF")
)
# YAML 1.1 (PyYAML's) reads `3e-4` and `1e3` as text: its floats need a dot. A person writes them so, and YAML
# 1.2 reads them as numbers; so does this loader.
StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+$"), list("-+0123456789")
)


class DuplicateKeyError(yaml.YAMLError):
    def __init__(self, key: Any, line: int) -> None:
        self.key = key
        self.line = line
        super().__init__(f"duplicate key {key!r} at line {line}")


def _construct_mapping(loader: StrictLoader, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
    loader.flatten_mapping(node)
    mapping: dict[Any, Any] = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in mapping:
            raise DuplicateKeyError(key, key_node.start_mark.line + 1)
        mapping[key] = loader.construct_object(value_node, deep=deep)
    return mapping


StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def load_yaml(path: str | Path) -> Any:
    """Parse a YAML file; any failure is a `DomainError` naming the file (and the line where YAML knows
    it)."""
    file = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as error:
        raise DomainError(file, "<file>", f"cannot be read: {error.strerror}") from None
    try:
        return yaml.load(text, Loader=StrictLoader)
    except DuplicateKeyError as error:
        raise DomainError(file, f"line {error.line}", f"duplicate name {error.key!r}") from None
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "<document>"
        problem = getattr(error, "problem", None) or str(error)
        raise DomainError(file, where, f"not valid YAML ({problem})") from None
