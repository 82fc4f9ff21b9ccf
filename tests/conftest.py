"""Shared fixtures: the shipped Quiz domain and simulator, loaded once per test session."""

from __future__ import annotations

import pytest

from hmarl.domain.loader import load_domain
from hmarl.domain.spec import Domain
from hmarl.paths import QUIZ_DOMAIN, QUIZ_USERS
from hmarl.sim.config import SimConfig, load_sim_config


@pytest.fixture(scope="session")
def quiz() -> Domain:
    return load_domain(QUIZ_DOMAIN)


@pytest.fixture(scope="session")
def quiz_sim(quiz: Domain) -> SimConfig:
    return load_sim_config(QUIZ_USERS, domain=quiz)
