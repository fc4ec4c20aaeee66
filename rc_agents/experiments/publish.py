"""Copy finished runs into a results folder for committing: config, metrics and summary only.

    python -m rc_agents.experiments.publish runs/ docs/results/runs/
    python -m rc_agents.experiments.publish runs/ docs/results/ablations/runs/ --match '*static*'

For every run below the source that has a ``summary.json`` (written only when a run finishes), the
destination gets ``config.json`` (without the fields that only describe the training machine,
``MACHINE_KEYS``), ``summary.json`` and ``metrics.jsonl.gz`` (gzip, fixed mtime, so re-publishing an
unchanged run rewrites identical bytes). Checkpoints, TensorBoard events and logs are never
copied. A run already published with the same summary is left alone; one published under the same
name with other training flags is refused (a budget or a setting that a sweep's run names do not
show must not replace a published run). ``rc_agents.experiments.report`` reads the gzipped
metrics as they are.
"""

from __future__ import annotations

import fnmatch
import gzip
import json
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import tyro

MACHINE_KEYS = ("runs_dir", "resume")
"""config.json fields that are paths on the training machine: dropped from published configs."""
PROVENANCE_KEYS = ("code_version", "platform", "resumed_on", "metrics_format")
"""config.json fields that say where and with what a run was made, not what it trained."""
OUTPUT_KEYS = ("progress", "print_every", "checkpoint_every", "device", "torch_threads")
"""flags that do not change what a run trains. A run that differs from a published one of its name
only in these and ``PROVENANCE_KEYS`` (a rerun on another machine, at a later commit) replaces it."""


@dataclass
class PublishArgs:
    """Flags of publish."""

    source: Annotated[str, tyro.conf.Positional]
    """folder of run directories (e.g. runs/)."""
    dest: Annotated[str, tyro.conf.Positional]
    """results folder (e.g. docs/results/runs/)."""
    match: tuple[str, ...] = ("*",)
    """publish only the runs whose folder name matches one of these shell patterns."""


def publish_run(run_dir: Path, dest_dir: Path) -> bool:
    """Copy one finished run; False when it is unfinished or already published unchanged."""
    summary = run_dir / "summary.json"
    if not summary.exists():
        return False
    target = dest_dir / run_dir.name
    if (target / "summary.json").exists() and (
        (target / "summary.json").read_bytes() == summary.read_bytes()
    ):
        return False
    config = json.loads((run_dir / "config.json").read_text(encoding="utf-8"))
    if (target / "config.json").exists():
        published = json.loads((target / "config.json").read_text(encoding="utf-8"))
        changed = sorted(
            k
            for k in set(config) | set(published)
            if k not in MACHINE_KEYS + PROVENANCE_KEYS + OUTPUT_KEYS
            and config.get(k) != published.get(k)
        )
        if changed:
            raise ValueError(
                f"{target} holds another run of that name (it differs in {', '.join(changed)}): "
                "give the new run another --run-name, or remove the published one first"
            )
    target.mkdir(parents=True, exist_ok=True)
    with open(target / "config.json", "w", encoding="utf-8") as f:
        json.dump({k: v for k, v in config.items() if k not in MACHINE_KEYS}, f, indent=2)
    shutil.copyfile(summary, target / "summary.json")
    with (
        open(run_dir / "metrics.jsonl", "rb") as src,
        open(target / "metrics.jsonl.gz", "wb") as f,
        gzip.GzipFile(filename="metrics.jsonl", mode="wb", fileobj=f, mtime=0) as out,
    ):
        shutil.copyfileobj(src, out)
    return True


def main(args: PublishArgs) -> list[Path]:
    """Publish every finished run under ``args.source`` whose name matches ``args.match``;
    returns the runs copied."""
    source, dest = Path(args.source), Path(args.dest)
    if not source.is_dir():
        sys.exit(f"error: {source} is not a directory")
    copied = []
    for summary in sorted(source.glob("*/summary.json")):
        if not any(fnmatch.fnmatchcase(summary.parent.name, m) for m in args.match):
            continue
        try:
            published = publish_run(summary.parent, dest)
        except ValueError as e:
            sys.exit(f"error: {e}")
        if published:
            copied.append(dest / summary.parent.name)
            print(f"published {summary.parent.name}")
    return copied


if __name__ == "__main__":
    main(tyro.cli(PublishArgs))
