"""The docs site's pages agree with the code: every registered ID has its animation on its family's
page, each family's term table states what its RewardSpec declares, the DM Control layout table
what the envs flatten, and the API reference names every public name of rc_envs.

The site itself is built by ``make docs`` (strict; in CI); these checks need no build.
"""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import gymnasium as gym
import pytest

import rc_envs

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _script(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up while the class is built
    spec.loader.exec_module(module)
    return module


animations = _script("animations")
hooks = _script("mkdocs_hooks")
IDS = animations.env_ids()
FAMILIES = sorted({animations.family(env_id) for env_id in IDS})


@pytest.fixture(scope="module")
def made() -> dict[str, dict]:
    """Per ID: its RewardSpec, observation size, action size and (DM Control) key layout."""
    out = {}
    for env_id in IDS:
        env = gym.make(env_id)
        out[env_id] = {
            "spec": env.unwrapped.reward_spec,
            "obs": env.observation_space.shape[0],
            "act": env.action_space.shape[0],
            "keys": getattr(env.unwrapped, "observation_keys", None),
        }
        env.close()
    return out


def _page(family: str) -> str:
    return (DOCS / "envs" / f"{family}.md").read_text(encoding="utf-8")


def _tables(text: str) -> list[list[list[str]]]:
    """Every markdown table of ``text`` as rows of stripped cells, the separator row dropped."""
    tables, rows = [], []
    for line in [*text.splitlines(), ""]:
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if not all(set(c) <= set("-: ") for c in cells):
                rows.append(cells)
        elif rows:
            tables.append(rows)
            rows = []
    return tables


def _term_rows(text: str) -> list[dict[str, str]]:
    """The rows of the page's term tables (header ``term | ... | range | group ... | weight``)."""
    rows = []
    for header, *body in _tables(text):
        names = [h.split()[0].lower() if h else "" for h in header]
        if names[0] == "term" and {"range", "group", "weight"} <= set(names):
            rows += [dict(zip(names, row, strict=True)) for row in body]
    return rows


def _range(cell: str) -> tuple[float, float, bool]:
    """``[-1, 1]``, ``{0, 100}, once``, ``(−1, 0]; declared [−1, 0]`` as (low, high, once)."""
    text = cell.replace("−", "-")
    once = "once" in text
    numbers = [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?", text.split("declared")[-1])]
    return min(numbers[:2]), max(numbers[:2]), once


def test_every_family_has_a_page_linked_from_the_overview():
    assert {"dmc", "highway", "pusht", "robot"} <= set(FAMILIES)
    envs = (DOCS / "envs.md").read_text(encoding="utf-8")
    for family in FAMILIES:
        assert (DOCS / "envs" / f"{family}.md").is_file(), f"docs/envs/{family}.md is missing"
        assert f"](envs/{family}.md)" in envs, f"docs/envs.md does not link envs/{family}.md"


@pytest.mark.parametrize("env_id", IDS)
def test_every_id_has_an_animation_on_its_family_page(env_id):
    name = animations.animation_name(env_id)
    path = DOCS / "img" / "envs" / name
    assert path.is_file(), f"{path} is missing: run make animations"
    assert path.stat().st_size < 300_000, f"{name}: keep each animation small"
    page = _page(animations.family(env_id))
    assert f"](../img/envs/{name})" in page and f"`{env_id}`" in page


@pytest.mark.parametrize("family", FAMILIES)
def test_the_term_table_is_what_the_spec_declares(family, made):
    rows = _term_rows(_page(family))
    ids = [env_id for env_id in IDS if animations.family(env_id) == family]
    seen = set()
    for row in rows:
        term = re.search(r"`(\w+)`", row["term"])[1]
        only = re.search(r"\((\w+)\)", row["term"])
        for env_id in ids:
            spec = made[env_id]["spec"]
            if term not in spec.terms or (only and only[1] not in env_id):
                continue
            seen.add((env_id, term))
            group = "base" if term in spec.base else "constraint"
            weight = (spec.base if group == "base" else spec.constraint)[term]
            bound = spec.bounds[term]
            assert row["group"].split()[0] == group, (env_id, term)
            assert float(row["weight"]) == weight, (env_id, term)
            assert _range(row["range"]) == (bound.low, bound.high, bound.once), (env_id, term)
    every = {(env_id, term) for env_id in ids for term in made[env_id]["spec"].terms}
    assert every == seen, f"terms without a row on docs/envs/{family}.md: {sorted(every - seen)}"


def test_the_dmc_layout_table_is_the_flattened_observation(made):
    rows = {row[0].strip("`"): row for row in _tables(_page("dmc"))[-1][1:]}
    for env_id in rc_envs.DMC_IDS:
        _, size, layout, act = rows[env_id]
        keys = made[env_id]["keys"]
        stated = [
            f"`{k}` {start}" if stop == start + 1 else f"`{k}` {start}:{stop}"
            for k, start, stop in keys
        ]
        assert layout == ", ".join(stated), env_id
        assert (int(size), int(act)) == (made[env_id]["obs"], made[env_id]["act"]), env_id


def test_the_api_reference_names_every_public_name():
    page = (DOCS / "api" / "rc_envs.md").read_text(encoding="utf-8")
    missing = [name for name in rc_envs.__all__ if f"::: rc_envs.{name}\n" not in page]
    assert not missing, f"docs/api/rc_envs.md lacks {missing}"


def test_the_home_page_links_resolve_in_docs():
    home = hooks.home_page((ROOT / "README.md").read_text(encoding="utf-8"))
    targets = re.findall(r"\]\(([^)\s]+)\)", home)
    assert targets
    for target in targets:
        path = target.split("#")[0]
        if path and not re.match(r"[a-z]+:", path):
            assert (DOCS / path).is_file(), f"README.md links {target}, which is not in docs/"


def test_no_table_cell_holds_a_pipe_in_code():
    """GitHub splits a table row at a ``|`` inside a code span, the site does not: the two would
    show different tables."""
    pages = [ROOT / "README.md", *(p for p in DOCS.rglob("*.md") if "runs" not in p.parts)]
    bad = [
        f"{page.relative_to(ROOT)}:{i}"
        for page in pages
        for i, line in enumerate(page.read_text(encoding="utf-8").splitlines(), 1)
        if line.startswith("|") and "|" in "".join(re.findall(r"`[^`]*`", line))
    ]
    assert not bad, f"a pipe inside code in a table row: {bad}"


@pytest.mark.parametrize(
    ("line", "opened"),
    [
        ("```diff rc_agents/nets.py", '```diff title="rc_agents/nets.py"'),
        ("```python file=my_envs.py", '```python title="my_envs.py"'),
        ("```text rtol=0.2", "```text"),
        ("```text unordered", "```text"),
        ("```python", "```python"),
    ],
)
def test_fences_keep_the_language_and_a_file_name(line, opened):
    assert hooks.fences(f"{line}\nx = 1\n```\n") == f"{opened}\nx = 1\n```\n"
