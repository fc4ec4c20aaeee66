"""The version is written once, in pyproject.toml: both packages read it from the installed
metadata, no source file repeats it, and CHANGELOG.md's newest release section names it.
(``make wheel-test`` builds, installs and uses the wheel itself.)"""

from __future__ import annotations

import importlib.metadata
import re
from pathlib import Path

import pytest

import rc_agents
import rc_envs

ROOT = Path(__file__).resolve().parents[1]
tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
VERSION = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["version"]


def test_both_packages_read_pyprojects_version_from_the_metadata():
    installed = importlib.metadata.version("reward-curriculum")
    assert installed == VERSION, "the installed metadata is stale: run `make venv`"
    assert rc_envs.__version__ == rc_agents.__version__ == VERSION


def test_no_source_file_writes_a_version():
    literal = re.compile(r"^__version__\s*=\s*['\"]", re.MULTILINE)
    sources = [p for package in ("rc_envs", "rc_agents") for p in (ROOT / package).rglob("*.py")]
    assert [str(p) for p in sources if literal.search(p.read_text(encoding="utf-8"))] == []


def test_the_newest_release_section_of_the_changelog_is_the_version():
    changelog = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    releases = re.findall(r"^## (\d+\.\d+\.\d+\S*) — (\S+)$", changelog, re.MULTILINE)
    assert releases, "CHANGELOG.md has no '## X.Y.Z — YYYY-MM-DD' section"
    version, date = releases[0]
    assert version == VERSION
    assert re.fullmatch(r"\d{4}-\d{2}-\d{2}", date), f"the {version} section is not dated: {date}"
