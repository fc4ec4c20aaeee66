"""MkDocs hooks for `make docs`: README.md as the home page, code fences as GitHub shows them, and
the docstrings' Sphinx roles as code.

README.md lives at the repository root and links into docs/ (``docs/agents.md``); the site is built
from docs/, so its home page is README.md with the ``docs/`` prefix of those links removed. A
relative link to anything outside docs/ stays as it is and fails the strict build.

GitHub takes the first word of a fence's info string as its language and ignores the rest; the
pages put a file name there (```` ```diff rc_agents/nets.py ````) or a directive that
tests/test_tutorials.py reads (```` ```text rtol=0.2 ````). SuperFences would not open such a
fence at all, so the hook keeps the language, shows a file name as the block's title and drops
the directives.

The docstrings are also read by ``help()``, and a few name other objects with Sphinx roles
(``:class:`TermRange```) or open a literal block with ``::``; ``SphinxRoles``, a griffe extension
that mkdocs.yml gives mkdocstrings, shows such a name as code and ends such a line with one colon.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import griffe
from mkdocs.config.defaults import MkDocsConfig
from mkdocs.structure.files import File, Files
from mkdocs.structure.pages import Page

README = Path(__file__).resolve().parents[1] / "README.md"
# The target of a markdown link or image, ``](docs/...)``, or an HTML ``src="docs/..."``.
DOCS_LINK = re.compile(r"(\]\(|src=\")docs/")
ROLE = re.compile(r":(?:class|meth|func|attr|mod|data|obj|exc):`~?([^`]+)`")
LITERAL_BLOCK = re.compile(r"::$", re.M)
FENCE_INFO = re.compile(r"^(?P<open>[ \t]*(?:`{3,}|~{3,})[\w+-]+)[ \t]+(?P<rest>\S.*)$", re.M)


def home_page(readme: str) -> str:
    """README.md's text with its links into docs/ made relative to docs/."""
    return DOCS_LINK.sub(r"\1", readme)


def _fence(match: re.Match[str]) -> str:
    """An opening fence with its language and, if the info string names a file, a title."""
    for word in match["rest"].split():
        name = word.removeprefix("file=")
        if "=" not in name and ("/" in name or "." in name):
            return f'{match["open"]} title="{name}"'
    return match["open"]


def fences(markdown: str) -> str:
    """``markdown`` with every fence's info string reduced to what SuperFences reads."""
    return FENCE_INFO.sub(_fence, markdown)


def on_files(files: Files, config: MkDocsConfig) -> Files:
    """Add index.md, generated from README.md, to the site's files."""
    files.append(File.generated(config, "index.md", content=home_page(README.read_text("utf-8"))))
    return files


def on_page_markdown(markdown: str, page: Page, config: MkDocsConfig, files: Files) -> str:
    """Open every fence SuperFences would not."""
    return fences(markdown)


class SphinxRoles(griffe.Extension):
    """Rewrite ``:role:`name``` in every docstring to the code span ``name``, a closing ``::``
    to ``:`` (the indented block after it is code in markdown too)."""

    def on_object(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        if obj.docstring is not None:
            text = ROLE.sub(r"``\1``", obj.docstring.value)
            obj.docstring.value = LITERAL_BLOCK.sub(":", text)
