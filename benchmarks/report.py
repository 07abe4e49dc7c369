"""A benchmark's result: its Markdown lines printed and, with ``--out``, written for docs/."""
from __future__ import annotations


def publish(lines: list[str], out: str | None, title: str | None = None) -> None:
    text = "\n".join(lines)
    print(text)
    if out:
        with open(out, "w") as f:
            f.write((f"# {title}\n\n" if title else "") + text + "\n")
