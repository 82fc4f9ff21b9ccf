"""The reachability search's results kept on disk: a hit is what a fresh search finds, a change is a miss."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from hmarl.domain import cache
from hmarl.domain.analysis import analyse
from hmarl.domain.loader import load_domain, parse_domain
from hmarl.yamlio import load_yaml
from tests.tiny import tiny, write


def test_a_stored_search_comes_back_whole_and_only_for_the_same_bytes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("HMARL_CACHE_DIR", str(tmp_path / "cache"))
    path = write(tmp_path, tiny())
    stats = analyse(parse_domain(load_yaml(path), file=str(path)))
    content = path.read_bytes()
    assert cache.load(content) is None
    cache.store(content, stats)
    assert cache.load(content) == stats
    loaded = cache.load(content)
    assert loaded is not None and loaded.states == stats.states and loaded.stacked == stats.stacked
    assert cache.load(content + b"\n# another file\n") is None


def test_an_unreadable_or_unwritable_cache_changes_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = write(tmp_path, tiny())
    content = path.read_bytes()
    folder = tmp_path / "cache"
    monkeypatch.setenv("HMARL_CACHE_DIR", str(folder))
    stats = analyse(parse_domain(load_yaml(path), file=str(path)))
    cache.store(content, stats)
    (stored,) = folder.iterdir()
    stored.write_text("{ not json")
    assert cache.load(content) is None
    blocked = tmp_path / "a-file"
    blocked.write_text("")
    monkeypatch.setenv("HMARL_CACHE_DIR", str(blocked / "below"))
    cache.store(content, stats)  # cannot be written: silently nothing
    assert cache.load(content) is None


def test_a_domain_loaded_again_is_the_same_object_until_one_of_its_files_changes(tmp_path: Path) -> None:
    """A second load of an unchanged file (and of the files it extends) is not parsed again; a change to
    either is read."""
    base = write(tmp_path, tiny(), "base.yaml")
    child = tmp_path / "child.yaml"
    child.write_text("extends: base.yaml\ndomain: child\n")
    first = load_domain(child)
    assert load_domain(child) is first
    changed = tiny()
    changed["user_acts"] = {"ok": "Okay.", "no": "No."}
    base.write_text(yaml.safe_dump(changed, sort_keys=False) + "\n# longer\n")
    again = load_domain(child)
    assert again is not first and set(again.user_acts) == {"ok", "no"}
    child.write_text("extends: base.yaml\ndomain: renamed\n")
    assert load_domain(child).name == "renamed"
