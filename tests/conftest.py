"""Shared fixtures: the shipped Quiz domain and simulator, loaded once per test session."""

from __future__ import annotations

import os

# As the command line does: the networks are small, and one thread per process is the fastest (torch reads
# this when it is first imported, which is after this file).
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("RL_LOGGING_LEVEL", "WARNING")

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
