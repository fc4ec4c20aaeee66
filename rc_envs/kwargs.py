"""Env keyword arguments from the command line: ``KEY=VALUE`` pairs, the values read as JSON."""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any


def parse_env_kwargs(pairs: Sequence[str]) -> dict[str, Any]:
    """``["k=v", ...]`` as a dict; each value is parsed as JSON when it is valid JSON, else kept as
    a string (``time_limit=200`` -> 200, ``base_terms=gpv`` -> "gpv"). A pair without ``=``, a key
    that is not an identifier or a key given twice raises ValueError."""
    out: dict[str, Any] = {}
    for pair in pairs:
        key, sep, raw = pair.partition("=")
        if not sep or not key.isidentifier():
            raise ValueError(f"--env-kwargs takes KEY=VALUE pairs, got {pair!r}")
        if key in out:
            raise ValueError(f"--env-kwargs gives {key!r} twice")
        try:
            out[key] = json.loads(raw)
        except json.JSONDecodeError:
            out[key] = raw
    return out
