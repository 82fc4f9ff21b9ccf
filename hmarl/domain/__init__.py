"""Domains: the declarative MSMDP hierarchy (variables, actions, subtasks, constraints, transitions, reward)."""

from hmarl.domain.analysis import DomainStats, analyse
from hmarl.domain.hierarchy import ControlChange, Stack, settle
from hmarl.domain.loader import load_domain, parse_domain
from hmarl.domain.spec import Domain, Subtask
from hmarl.errors import DomainError

__all__ = [
    "ControlChange",
    "Domain",
    "DomainError",
    "DomainStats",
    "Stack",
    "Subtask",
    "analyse",
    "load_domain",
    "parse_domain",
    "settle",
]
