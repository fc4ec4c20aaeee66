"""A run that crashes after a given iteration, for the resume tests."""

from __future__ import annotations

import pytest

from rc_agents.session import Session


class Crash(Exception):
    """Raised by :func:`crash_after` in place of a killed process."""


def crash_after(monkeypatch: pytest.MonkeyPatch, iteration: int) -> None:
    """Make ``Session.end_iteration`` raise ``Crash`` after logging ``iteration``."""
    original = Session.end_iteration

    def crashing(self, agent, metrics):
        original(self, agent, metrics)
        if self.iteration == iteration:
            raise Crash

    monkeypatch.setattr(Session, "end_iteration", crashing)
