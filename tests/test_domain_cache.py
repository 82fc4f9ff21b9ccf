"""The reachability search's results kept on disk: a hit is what a fresh search finds, a change is a miss."""

from __future__ import annotations

from pathlib import Path

import pytest

from hmarl.domain import cache
from hmarl.domain.analysis import analyse
from hmarl.domain.loader import parse_domain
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
