"""Markdown output of the reports: tables with escaped cells."""
from __future__ import annotations


def _md_cell(x) -> str:
    """A table cell's text: pipes escaped (``|theta/a|`` would split the cell), no line breaks."""
    return str(x).replace("\\", "\\\\").replace("|", "\\|").replace("\n", " ")


def md_table(head, rows) -> list[str]:
    """Lines of a markdown table (used by the report chains), cells escaped (:func:`_md_cell`)."""
    return ["| " + " | ".join(_md_cell(h) for h in head) + " |", "|" + "---|" * len(head)] + \
        ["| " + " | ".join(_md_cell(x) for x in r) + " |" for r in rows]
