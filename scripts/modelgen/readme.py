"""Pieces of the generated README.md files."""
from __future__ import annotations

from collections.abc import Sequence


def cell(x: object) -> str:
    """A table cell: numbers in ``:g`` form, anything else as its text."""
    return f"{x:g}" if isinstance(x, (int, float)) else str(x)


def span(lower: float, upper: float) -> str:
    """A range cell, ``lower .. upper`` in ``:g`` form."""
    return f"{lower:g} .. {upper:g}"


def markdown_table(columns: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A Markdown table (no trailing newline) of ``rows`` under the ``columns`` headings."""
    lines = ["| " + " | ".join(columns) + " |", "| " + " | ".join("---" for _ in columns) + " |"]
    lines += ["| " + " | ".join(cell(x) for x in row) + " |" for row in rows]
    return "\n".join(lines)
