"""The cards of a Nastran bulk data file, read the way Nastran reads them.

A card is its name and its data fields, in free field (commas), small field (8 columns) or large
field (a name ending in ``*``: 8 columns, then four of 16), over any number of continuation lines.
Each line holds eight data fields (a large-field line four, so two make one), so the k-th field of
a card's n-th line is ``data[8 * n + k - 2]`` in the Quick Reference Guide's numbering (k = 2..9).
``INCLUDE`` files are read in place; the bulk data runs from ``BEGIN BULK`` (or from the start, in a
file of bulk data alone) to ``ENDDATA`` (or the end).  Text after a ``$`` is a comment.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from ..errors import MeshError
from ..limits import MAX_MAGNITUDE

_EXPONENT = re.compile(r"^([+-]?[0-9.]+)([+-][0-9]+)$")   # Nastran's 1.-2 for 1.e-2
_DEPTH = 20   # INCLUDE files within each other: deeper is taken for a loop


@dataclass(slots=True)
class Card:
    name: str          # upper case, without the large field's '*'
    data: list[str]    # the data fields (module docstring), stripped; blank ones are ''
    path: Path         # the file of its first line, and that line's number
    line: int

    @property
    def where(self) -> str:
        return f"'{self.path}' line {self.line}"

    def field(self, k: int) -> str:
        return self.data[k] if k < len(self.data) else ""

    def integer(self, k: int, default: int = 0) -> int:
        return self._value(k, int, default, "an integer")

    def number(self, k: int, default: float = 0.0) -> float:
        return self._value(k, to_finite, default, f"a finite number of magnitude at most {MAX_MAGNITUDE:g}")

    def _value(self, k: int, convert, default, kind: str):
        text = self.data[k] if k < len(self.data) else ""
        try:
            return convert(text) if text else default
        except ValueError:
            raise MeshError(f"{self.name} card at {self.where}: {_field_name(k)} is '{text}', not {kind}") from None


def _field_name(k: int) -> str:
    return f"field {k % 8 + 2}" + (f" of its continuation line {k // 8}" if k >= 8 else "")


def to_finite(field: str) -> float:
    """A field's number (Nastran's 1.-2 and 1.D-2 too), refused (ValueError) where it is NaN or
    beyond MAX_MAGNITUDE, whose powers overflow (:mod:`shellbody.limits`)."""
    try:
        value = float(field)
    except ValueError:
        value = float(_EXPONENT.sub(r"\1e\2", field.strip().upper().replace("D", "E")))
    if not abs(value) <= MAX_MAGNITUDE:
        raise ValueError(field)
    return value


def _line_fields(line: str, large: bool) -> list[str]:
    """A line's data fields, without its name (or continuation mark) and end mark."""
    if "," in line:
        fields = [f.strip() for f in line.split(",")]
        return fields[1:9] + fields[10:] if len(fields) > 9 else fields[1:]
    if large:
        return [line[k:k + 16].strip() for k in (8, 24, 40, 56)]
    return [line[k:k + 8].strip() for k in (8, 16, 24, 32, 40, 48, 56, 64)]


def _continues(line: str) -> bool:
    return line[:1] in ("+", "*", ",") or line[:8].strip() == ""


def _lines(path: Path, text: str, depth: int = 0) -> list[tuple[str, Path, int]]:
    """(line, file, line number) of ``text`` with comments and blank lines dropped and INCLUDE
    files in place."""
    out: list[tuple[str, Path, int]] = []
    raw = text.splitlines()
    k = 0
    while k < len(raw):
        line = raw[k].split("$")[0].rstrip() if "$" in raw[k] else raw[k].rstrip()
        k += 1
        if not line:
            continue
        if line.lstrip()[:7].upper() == "INCLUDE":
            name, where = line.strip()[7:].strip(), f"'{path}' line {k}"
            while name.count("'") == 1 and k < len(raw):   # a quoted name continued on the next lines
                name += raw[k].split("$")[0].strip()
                k += 1
            out += _included(path, name.strip("'\" "), where, depth)
            continue
        out.append((line, path, k))
    return out


def _included(path: Path, name: str, where: str, depth: int) -> list[tuple[str, Path, int]]:
    included = Path(name) if Path(name).is_absolute() else path.parent / name
    if depth >= _DEPTH:
        raise MeshError(f"mesh file '{path}': the INCLUDE at {where} is {_DEPTH} deep in others: do they include "
                        "each other?")
    if not included.is_file():
        raise MeshError(f"mesh file '{path}': the INCLUDE file '{included}' at {where} does not exist")
    return _lines(included, included.read_text(errors="replace"), depth + 1)


def _bulk(lines: list[tuple[str, Path, int]]) -> list[tuple[str, Path, int]]:
    """The bulk data lines: after BEGIN BULK (all, if there is none) and before ENDDATA."""
    heads = [line.lstrip()[:16].upper() for line, _, _ in lines]
    start = next((k + 1 for k, h in enumerate(heads) if re.match(r"BEGIN\s+BULK", h)), 0)
    end = next((k for k, h in enumerate(heads) if k >= start and h.startswith("ENDDATA")), len(lines))
    return lines[start:end]


def bulk_cards(path: Path, text: str) -> list[Card]:
    """The bulk data cards of the Nastran file ``path`` whose text is ``text`` (module docstring)."""
    lines = _bulk(_lines(path, text))
    continued = [_continues(line) for line, _, _ in lines[1:]] + [False]
    cards: list[Card] = []
    k = 0
    while k < len(lines):
        line, source, number = lines[k]
        name = (line.split(",", 1)[0] if "," in line else line[:8]).strip().upper()
        large = name.endswith("*")
        data = _line_fields(line, large)
        k += 1
        while continued[k - 1]:
            data += [""] * (-len(data) % (4 if large else 8))   # a line's blank fields up to its width
            data += _line_fields(lines[k][0], large)
            k += 1
        cards.append(Card(name.rstrip("*"), data, source, number))
    return cards
