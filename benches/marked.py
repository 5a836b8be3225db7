"""Replace a generated block of a Markdown file: the text between `<!-- NAME: begin -->` and
`<!-- NAME: end -->`, so that a benchmark rewrites its own table and leaves the prose around it."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Callable, Optional


def replace_block(path: Path, name: str, text: str) -> None:
    begin, end = f"<!-- {name}: begin -->", f"<!-- {name}: end -->"
    doc = path.read_text()
    if begin not in doc or end not in doc:
        sys.exit(f"{path}: no {begin} … {end} markers")
    head, rest = doc.split(begin, 1)
    path.write_text(f"{head}{begin}\n{text}\n{end}{rest.split(end, 1)[1]}")


def report(out: dict, update: Optional[Path], name: str, table: Callable[[], str]) -> None:
    """A benchmark's figures as JSON on stdout and, with --update, its table in the Markdown file."""
    json.dump(out, sys.stdout, indent=1)
    print()
    if update:
        replace_block(update, name, table())


def load_text(load: list) -> str:
    """A load average as /proc/loadavg writes it."""
    return " ".join(f"{x:.2f}" for x in load)
