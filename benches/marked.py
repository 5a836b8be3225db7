"""Replace a generated block of a Markdown file: the text between `<!-- NAME: begin -->` and
`<!-- NAME: end -->`, so that a benchmark rewrites its own table and leaves the prose around it."""

from __future__ import annotations

import sys
from pathlib import Path


def replace_block(path: Path, name: str, text: str) -> None:
    begin, end = f"<!-- {name}: begin -->", f"<!-- {name}: end -->"
    doc = path.read_text()
    if begin not in doc or end not in doc:
        sys.exit(f"{path}: no {begin} … {end} markers")
    head, rest = doc.split(begin, 1)
    path.write_text(f"{head}{begin}\n{text}\n{end}{rest.split(end, 1)[1]}")
