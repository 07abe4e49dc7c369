"""A benchmark's result: its Markdown lines printed and, with ``--out``, written for docs/."""
from __future__ import annotations


def publish(lines: list[str], out: str | None, title: str | None = None) -> None:
    text = "\n".join(lines)
    print(text)
    if out:
        with open(out, "w") as f:
            f.write((f"# {title}\n\n" if title else "") + text + "\n")


def table(header: list[str], rows: list[list[str]], align: str | None = None) -> list[str]:
    """A Markdown table's lines: ``align`` has an 'l' or 'r' a column (default: the first left,
    the rest right, as numbers)."""
    align = align or "l" + "r" * (len(header) - 1)
    line = lambda cells: "| " + " | ".join(cells) + " |"
    return [line(header), "|" + "|".join("---:" if a == "r" else "---" for a in align) + "|", *map(line, rows)]
