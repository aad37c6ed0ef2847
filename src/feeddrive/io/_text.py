"""Text traces: CSV/TSV with a sniffed delimiter and decimal mark, whitespace ``.dat``,
and the TwinCAT 3 Scope View CSV export.

Delimiter: the first of ``; TAB , |`` that splits the first lines into the same
number (> 1) of cells; if none does, runs of whitespace. Decimal comma: when
the delimiter is not a comma and the numbers are written ``1,5``. Header: the
first line is a header when one of its cells is not a number; its cells may
carry units, ``x [mm]`` or ``v (m/min)``. Without a header, columns are named
``"1"``, ``"2"``, ... as in the DaISy descriptions.

TwinCAT Scope View export (the layout supported, "Timelines: All"): a block of
``key<sep>value`` lines about the scope, then a block in which each channel has
a pair of columns side by side, ``Name<sep>CHANNEL``, ``SampleTime[ms]<sep>1``,
optionally ``Unit<sep>mm`` and other keys (``NetId``, ``SymbolName``,
``Data-Type``, ...), then the data, for each channel a pair (timestamp in ms
since the first sample, value), and optionally a last line ``EOF``. Not
supported: the binary ``.svb`` export, "Timelines: None" (no time column) and
one time column shared by several channels.
"""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path

import numpy as np
import pandas as pd

from feeddrive.exceptions import DataError
from feeddrive.io._table import Table
from feeddrive.io.units import split_header

__all__ = ["read_text"]

_DELIMITERS = (";", "\t", ",", "|")
_NUMBER = re.compile(r"^[+-]?(\d+([.,]\d*)?|[.,]\d+)([eE][+-]?\d+)?$|^[+-]?(nan|inf)$", re.I)
_DECIMAL_COMMA = re.compile(r"(^|[^\d,])[+-]?\d+,\d+([eE][+-]?\d+)?($|[^\d,])")
#: Lines looked at to sniff the layout.
SNIFF_LINES = 50


def _decode(path: Path, raw: bytes) -> str:
    if not raw.strip():
        raise DataError(f"{path}: the file is empty")
    if b"\x00" in raw:
        raise DataError(f"{path}: the file holds binary data (NUL bytes), not text")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    return text.replace("\r\n", "\n").replace("\r", "\n")


def _split(line: str, sep: str | None) -> list[str]:
    return line.split() if sep is None else next(csv.reader([line], delimiter=sep))


def _sniff_delimiter(lines: list[str]) -> str | None:
    for sep in _DELIMITERS:
        counts = {len(_split(line, sep)) for line in lines}
        if len(counts) == 1 and counts.pop() > 1:
            return sep
    return None


def _is_number(cell: str) -> bool:
    return bool(_NUMBER.match(cell.strip()))


def read_text(path: Path, raw: bytes) -> Table:
    """Parse a text trace into a :class:`Table` (TwinCAT export or plain table)."""
    text = _decode(path, raw)
    lines = [line for line in text.split("\n") if line.strip()]
    if not lines:
        raise DataError(f"{path}: the file holds no line of text")
    head = lines[:SNIFF_LINES]
    if _split(head[0], _sniff_delimiter(head[:2]) or "\t")[0].strip() == "Name" and any(
        line.startswith("SampleTime") for line in head
    ):
        return _read_twincat(path, lines)
    sep = _sniff_delimiter(head)
    first = _split(head[0], sep)
    has_header = not all(_is_number(c) for c in first if c.strip())
    body = head[1:] if has_header else head
    decimal = "," if sep != "," and any(_DECIMAL_COMMA.search(line) for line in body) else "."
    try:
        frame = pd.read_csv(
            io.StringIO(text),
            sep=r"\s+" if sep is None else sep,
            header=0 if has_header else None,
            decimal=decimal,
            skip_blank_lines=True,
            engine="c" if sep is not None else "python",
            dtype=None if decimal == "." else str,
        )
    except (ValueError, pd.errors.ParserError, csv.Error) as exc:
        raise DataError(f"{path}: cannot read it as a table: {str(exc).strip()}") from None
    if has_header:
        keep = [c for c in frame.columns if not str(c).startswith("Unnamed:")]
        frame = frame[keep]
    else:
        frame.columns = [str(j + 1) for j in range(frame.shape[1])]
    return _frame_table(path, frame, decimal)


def _frame_table(path: Path, frame: pd.DataFrame, decimal: str) -> Table:
    names, units = [], {}
    for header in map(str, frame.columns):
        name, unit = split_header(header)
        names.append(name)
        units[name] = unit
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise DataError(f"{path}: column name(s) {', '.join(map(repr, dup))} appear twice")
    if frame.shape[0] == 0:
        raise DataError(f"{path}: the table has a header but no data rows")
    frame.columns = names

    def load(wanted: list[str]) -> dict[str, np.ndarray]:
        return {n: frame[n].to_numpy() for n in wanted}

    return Table(path, tuple(names), units, load, decimal=decimal)


def _read_twincat(path: Path, lines: list[str]) -> Table:
    sep = _sniff_delimiter(lines[:2]) or "\t"
    rows = [_split(line, sep) for line in lines]
    if rows[-1] and rows[-1][0].strip() == "EOF":
        rows = rows[:-1]
    start = next((i for i, r in enumerate(rows) if r and _is_number(r[0])), None)
    if start is None:
        raise DataError(f"{path}: TwinCAT export without data rows")
    name_rows = [i for i in range(start) if rows[i][0].strip() == "Name"]
    channel_row = rows[name_rows[-1]]
    if len(channel_row) < 2 or len(name_rows) < 2:
        raise DataError(f"{path}: TwinCAT export without a channel header ('Name' block)")
    block = rows[name_rows[-1] : start]
    width = max(len(r) for r in rows[start:])
    if width % 2:
        raise DataError(
            f"{path}: TwinCAT data rows have {width} cells; each channel needs a pair "
            "(timestamp [ms], value)"
        )
    names = [channel_row[j].strip() for j in range(1, width, 2) if j < len(channel_row)]
    if len(names) != width // 2:
        raise DataError(f"{path}: {width // 2} channels in the data, {len(names)} names")
    units = {n: "" for n in names}
    for r in block:
        if r[0].strip() == "Unit":
            units.update({n: r[2 * j + 1].strip() for j, n in enumerate(names)})
    body = [r + [""] * (width - len(r)) for r in rows[start:]]
    cells = np.array(body, dtype=object)
    comma = sep != "," and any(_DECIMAL_COMMA.search(line) for line in lines[start:][:SNIFF_LINES])
    columns, stamps = {}, {}
    for j, n in enumerate(names):
        stamps[n] = f"{n}.t"
        units[stamps[n]] = "ms"
        columns[stamps[n]] = cells[:, 2 * j]
        columns[n] = cells[:, 2 * j + 1]

    def load(wanted: list[str]) -> dict[str, np.ndarray]:
        return {w: columns[w] for w in wanted}

    return Table(
        path, tuple(columns), units, load, timestamps=stamps, decimal="," if comma else "."
    )
