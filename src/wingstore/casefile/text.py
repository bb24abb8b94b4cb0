"""Case-file text: the file read (UTF-8, a byte-order mark dropped) and where each key is, for ``file:line: key``.

TOML is parsed by ``tomllib``, which keeps no line numbers; these functions find the line of a table header,
a key (dotted keys in full, the keys of one-line inline tables) or an element of an array of tables, so that
every error of a case file can name its file, line and key.
"""

from __future__ import annotations

import re
from pathlib import Path

from ..config import ConfigError

__all__ = ["CaseFileError"]


class CaseFileError(ConfigError):
    """A bad case file; the message names file, line and key."""


def _strip_comment(line: str) -> str:
    """``line`` without its comment (a ``#`` outside a string)."""
    quote = None
    for i, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            return line[:i]
    return line


def _key_path(text: str) -> tuple[str, ...]:
    """``a.b."c.d"`` -> ("a", "b", "c.d"): dots inside a quoted key belong to the key."""
    parts, current, quote = [], "", None
    for ch in text:
        if quote:
            if ch == quote:
                quote = None
            else:
                current += ch
        elif ch in "\"'":
            quote = ch
        elif ch == ".":
            parts.append(current.strip())
            current = ""
        else:
            current += ch
    parts.append(current.strip())
    return tuple(parts)


def _key_lines(text: str) -> dict[tuple[str, ...], int]:
    """1-based line of every key path of a TOML text: table headers, keys (dotted ones in full), and the keys of
    one-line inline tables (``plate = { thickness = 1e-3 }`` gives ("plate", "thickness"))."""
    lines: dict[tuple[str, ...], int] = {}
    current: tuple[str, ...] = ()
    for n, raw in enumerate(text.splitlines(), start=1):
        line = _strip_comment(raw).strip()
        m = re.fullmatch(r"\[\[?\s*([A-Za-z0-9_.\-\"' ]+?)\s*\]\]?", line)
        if m:
            current = _key_path(m.group(1))
            lines.setdefault(current, n)  # an array of tables: its first element (``_element_lines``: the others)
            continue
        m = re.match(r"([A-Za-z0-9_.\-\"' ]+?)\s*=\s*(.*)$", line)
        if not m:
            continue
        path = current + _key_path(m.group(1))
        for k in range(1, len(path) + 1):  # a dotted key also defines its parent tables
            lines.setdefault(path[:k], n)
        value = m.group(2)
        if value.startswith("{"):
            for key in re.findall(r"(?:^|[{,])\s*([A-Za-z0-9_\-]+)\s*=", value):
                lines.setdefault(path + (key,), n)
    return lines


def _element_lines(text: str, table: str) -> list[dict]:
    """Lines of each element of the array of tables ``[[table]]``: ``{None: header line, key: line}``."""
    out: list[dict] = []
    inside = False
    for n, raw in enumerate(text.splitlines(), start=1):
        line = _strip_comment(raw).strip()
        if line.startswith("["):
            inside = re.fullmatch(r"\[\[\s*" + re.escape(table) + r"\s*\]\]", line) is not None
            if inside:
                out.append({None: n})
            continue
        m = re.match(r"([A-Za-z0-9_\-]+)\s*=", line)
        if inside and m:
            out[-1].setdefault(m.group(1), n)
    return out


def _locate(text: str, table: str | None, key: str | None) -> int | None:
    """1-based line of ``key`` in ``[table]`` (or of the table, or of a top-level key ``table``)."""
    if table is None:
        return None
    lines = _key_lines(text)
    if key is not None and (table, key) in lines:
        return lines[(table, key)]
    return lines.get((table,))


def _read_text(path) -> str:
    """The text of a case file (UTF-8; a byte-order mark is dropped); errors name the file."""
    if str(path) == "":
        raise CaseFileError("case: empty file name")
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise CaseFileError(f"{path}: cannot read ({exc.strerror})") from None
    try:
        return raw.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as exc:
        raise CaseFileError(f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start})") from None
