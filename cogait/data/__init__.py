"""Reference data shipped with cogait (copied from shared/data with their source lines kept).

Each CSV starts with ``#`` lines that name the exact source and licence; :func:`load_table` returns
those lines with the rows so that reports can cite them.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from functools import cache
from importlib import resources


@dataclass(frozen=True)
class Table:
    """A CSV table: its ``#`` source lines, column names and rows as strings."""

    name: str
    source: tuple[str, ...]
    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]

    def column(self, name: str) -> list[str]:
        """All values of one column, as strings."""
        i = self.columns.index(name)
        return [row[i] for row in self.rows]

    def row(self, key_column: str, key: str) -> dict[str, str]:
        """The first row whose ``key_column`` equals ``key``, as a dict."""
        i = self.columns.index(key_column)
        for row in self.rows:
            if row[i] == key:
                return dict(zip(self.columns, row, strict=True))
        raise KeyError(f"{self.name}: no row with {key_column} == {key!r}")


@cache
def load_table(filename: str) -> Table:
    """Read one shipped CSV file (once: tables are immutable)."""
    text = resources.files(__package__).joinpath(filename).read_text(encoding="utf-8")
    lines = text.splitlines()
    source = tuple(line.lstrip("# ").rstrip() for line in lines if line.startswith("#"))
    body = [line for line in lines if line.strip() and not line.startswith("#")]
    reader = csv.reader(body)
    columns = tuple(next(reader))
    rows = tuple(tuple(r) for r in reader)
    return Table(filename, source, columns, rows)
