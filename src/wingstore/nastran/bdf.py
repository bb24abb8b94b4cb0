"""Nastran bulk data, read into cards: fixed (8), free (comma) and large (16, ``*``) field.

The reader follows the MSC Nastran Quick Reference Guide's rules for the bulk data section:

- a card's first field holds its name; a line whose first field is blank or starts with ``+``
  or ``*`` continues the card before it (the continuation markers of field 10 are not
  matched: continuations must follow their parent, as every Nastran deck writer puts them);
- fixed format: 8 columns a field, 10 fields a line; large field (``GRID*``): 16 columns,
  4 data fields a line; free field: fields separated by commas (8 data fields a line, 4
  for a large-field name); tabs advance to the next multiple of 8 columns;
- ``$`` starts a comment anywhere on a line;
- ``INCLUDE 'file'`` reads that file in place, its path relative to the including file;
- the executive and case control sections (before ``BEGIN BULK``) are kept as text lines
  (:attr:`BulkData.case_control`); ``ENDDATA`` ends the deck.

Every field is kept as text; :class:`Card` turns a field into a number only when the
import asks for it, so cards the import does not use are never interpreted. A problem is a
:class:`NastranError` with one line ``file:line: CARD: reason``.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

from ..config import ConfigError

__all__ = ["NastranError", "Card", "BulkData", "read_bulk", "parse_real", "parse_int"]


class NastranError(ConfigError):
    """A Nastran input the import cannot take; the message is one line ``file:line: CARD: reason``."""


_INT = re.compile(r"^[+-]?\d+$")
# Nastran reals: a decimal point is required; the exponent may be written E/D or implicitly (1.0-3)
_REAL = re.compile(r"^([+-]?(?:\d+\.\d*|\.\d+))(?:[ED]([+-]?\d+)|([+-]\d+))?$")
_REAL_NOPOINT = re.compile(r"^([+-]?\d+)(?:[ED]([+-]?\d+))$")


def parse_int(text: str) -> int | None:
    """The integer a field holds, or None where it is not an integer."""
    s = text.strip()
    return int(s) if _INT.match(s) else None


def parse_real(text: str) -> float | None:
    """The real a field holds (``1.``, ``.5``, ``1.E-3``, ``1.0D-3``, ``1.0-3``), or None where it is not a real."""
    s = text.strip().upper()
    m = _REAL.match(s)
    if m:
        mant, exp = m.group(1), m.group(2) or m.group(3)
    else:
        m = _REAL_NOPOINT.match(s)
        if not m:
            return None
        mant, exp = m.group(1), m.group(2)
    return float(f"{mant}E{exp}") if exp else float(mant)


_REQUIRED = object()


@dataclasses.dataclass(frozen=True, eq=False)
class Card:
    """One bulk data card: its name, its data fields as text, and where it starts.

    ``fields[i]`` is data field ``i + 1`` of the card counted as Nastran does across continuation
    lines without their markers (field 1 is the first after the name; field 9 is the first of the
    first continuation).
    """

    name: str
    fields: tuple[str, ...]
    file: str
    line: int
    problem: str = ""

    def where(self) -> str:
        """``file:line: NAME`` of this card, the prefix of its errors."""
        return f"{self.file}:{self.line}: {self.name}"

    def error(self, reason: str) -> NastranError:
        """The one-line error for this card."""
        return NastranError(f"{self.where()}: {reason}")

    def raw(self, i: int) -> str:
        """Field ``i`` (1-based) as text, blank where the card is shorter."""
        if self.problem:
            raise self.error(self.problem)
        return self.fields[i - 1].strip().upper() if 0 < i <= len(self.fields) else ""

    def blank(self, i: int) -> bool:
        """Whether field ``i`` is blank (or absent)."""
        return self.raw(i) == ""

    def int(self, i: int, label: str, default=_REQUIRED) -> int:
        """Integer field ``i``; blank gives ``default`` (an error where the field is required)."""
        s = self.raw(i)
        if s == "":
            if default is _REQUIRED:
                raise self.error(f"field {i} ({label}) is required")
            return default
        v = parse_int(s)
        if v is None:
            raise self.error(f"field {i} ({label}) {s!r} is not an integer")
        return v

    def real(self, i: int, label: str, default=_REQUIRED) -> float:
        """Real field ``i`` (a decimal point required, as Nastran requires); blank gives ``default``."""
        s = self.raw(i)
        if s == "":
            if default is _REQUIRED:
                raise self.error(f"field {i} ({label}) is required")
            return default
        v = parse_real(s)
        if v is None:
            hint = f" (write {s}.)" if parse_int(s) is not None else ""
            raise self.error(f"field {i} ({label}) {s!r} is not a real number{hint}")
        return v

    def str(self, i: int, label: str, default=_REQUIRED) -> str:
        """Character field ``i``; blank gives ``default`` (an error where the field is required)."""
        s = self.raw(i)
        if s == "":
            if default is _REQUIRED:
                raise self.error(f"field {i} ({label}) is required")
            return default
        return s

    def n_fields(self) -> int:
        """Number of fields up to the last non-blank one."""
        n = len(self.fields)
        while n and not self.fields[n - 1].strip():
            n -= 1
        return n

    def ints_thru(self, start: int, label: str) -> list[int]:
        """Integers from field ``start`` on, with ``a THRU b`` ranges expanded (SET1, AELIST)."""
        out: list[int] = []
        i, n = start, self.n_fields()
        while i <= n:
            s = self.raw(i)
            if s == "":
                i += 1
                continue
            if s == "THRU":
                if not out or i + 1 > n:
                    raise self.error(f"field {i} ({label}): THRU needs a number on each side")
                hi = self.int(i + 1, label)
                lo = out[-1]
                if hi < lo:
                    raise self.error(f"field {i + 1} ({label}): THRU range {lo} to {hi} is empty")
                out.extend(range(lo + 1, hi + 1))
                i += 2
                continue
            out.append(self.int(i, label))
            i += 1
        return out


@dataclasses.dataclass(frozen=True, eq=False)
class BulkData:
    """The cards of a deck by name (in reading order) and its executive/case control text."""

    cards: dict
    case_control: tuple[tuple[str, int, str], ...]
    files: tuple[str, ...]

    def get(self, name: str) -> list[Card]:
        """The cards named ``name`` in file order (empty if none)."""
        return self.cards.get(name, [])

    def names(self) -> set[str]:
        """The names of the cards present."""
        return set(self.cards)


def _label(path: Path) -> str:
    return str(path)


def _fields_of(line: str, where: str, lineno: int) -> tuple[str, list[str], str]:
    """(first field, data fields, problem) of one bulk data line (comment already removed)."""
    line = line.expandtabs(8).rstrip()
    if "," in line:
        parts = line.split(",")
        first = parts[0].strip()
        large = first.endswith("*") or first.startswith("*")
        width = 4 if large else 8
        data = parts[1:1 + width]
        extra = [p for p in parts[2 + width:] if p.strip()]
        problem = (f"more than {width} data fields on a free-field line ({len(parts) - 1} fields)"
                   if extra else "")
        data += [""] * (width - len(data))
        return first, data, problem
    first = line[:8].strip()
    if "*" in first:
        return first, [line[8 + 16 * k:24 + 16 * k] for k in range(4)], ""
    return first, [line[8 + 8 * k:16 + 8 * k] for k in range(8)], ""


_INCLUDE = re.compile(r"^\s*INCLUDE\s*(.*)$", re.IGNORECASE)


def _include_target(rest: str, where: str) -> str:
    rest = rest.strip()
    if rest[:1] in ("'", '"'):
        q = rest[0]
        end = rest.find(q, 1)
        if end < 0:
            raise NastranError(f"{where}: INCLUDE: the quoted file name must close on the same line")
        return rest[1:end]
    if not rest:
        raise NastranError(f"{where}: INCLUDE: no file name")
    return rest.split()[0]


def _strip_comment(raw: str) -> str:
    return raw.split("$", 1)[0].rstrip("\r\n")


def read_bulk(path) -> BulkData:
    """Read a deck (and its INCLUDEd files) into :class:`BulkData`.

    Parameters
    ----------
    path : str or Path
        The deck. A file without ``BEGIN BULK`` is read as bulk data throughout (an included file).

    Raises
    ------
    NastranError
        A missing or unreadable file, an INCLUDE loop, an OP2 (binary) file.
    """
    path = Path(path)
    _refuse_binary(path)
    cards: dict[str, list[Card]] = {}
    case: list[tuple[str, int, str]] = []
    files: list[str] = []
    state = {"bulk": False, "done": False}
    pending: list = []  # [name, fields, file, line, problem]

    def flush():
        if pending:
            name, fields, f, ln, problem = pending
            cards.setdefault(name, []).append(Card(name, tuple(fields), f, ln, problem))
            pending.clear()

    def read(p: Path, stack: tuple, where: str):
        if p.resolve() in stack:
            raise NastranError(f"{where}: INCLUDE: {p} includes itself")
        try:
            text = p.read_text(encoding="latin-1")
        except FileNotFoundError:
            raise NastranError(f"{where}: INCLUDE: {p} not found") from None
        except OSError as exc:
            raise NastranError(f"{where}: INCLUDE: cannot read {p} ({exc.strerror})") from None
        files.append(str(p))
        if not stack:  # the main file: a deck with BEGIN BULK starts in executive control
            state["bulk"] = not any(re.match(r"^\s*BEGIN\s+(BULK|SUPER)", ln, re.IGNORECASE)
                                    for ln in (_strip_comment(x) for x in text.splitlines()))
        label = _label(p)
        for lineno, raw in enumerate(text.splitlines(), start=1):
            if state["done"]:
                return
            line = _strip_comment(raw)
            if not line.strip():
                continue
            m = _INCLUDE.match(line)
            if m:
                flush()
                target = _include_target(m.group(1), f"{label}:{lineno}")
                tp = Path(target)
                if not tp.is_absolute():
                    tp = p.parent / tp
                _refuse_binary(tp, f"{label}:{lineno}: INCLUDE")
                read(tp, stack + (p.resolve(),), f"{label}:{lineno}")
                continue
            if not state["bulk"]:
                if re.match(r"^\s*BEGIN\s+(BULK|SUPER)", line, re.IGNORECASE):
                    state["bulk"] = True
                else:
                    case.append((label, lineno, line.strip()))
                continue
            if line.strip().upper().startswith("ENDDATA"):
                flush()
                state["done"] = True
                return
            first, data, problem = _fields_of(line, label, lineno)
            if first == "" or first[0] in "+*":
                if not pending:
                    raise NastranError(f"{label}:{lineno}: continuation line with no card before it")
                pending[1].extend(data)
                if problem and not pending[4]:
                    pending[4] = problem
                continue
            flush()
            name = first.rstrip("*").upper()
            pending.extend([name, list(data), label, lineno, problem])
        return

    read(path, (), f"{path}")
    flush()
    return BulkData(cards=cards, case_control=tuple(case), files=tuple(files))


def _refuse_binary(path: Path, where: str | None = None) -> None:
    where = where or str(path)
    if path.suffix.lower() == ".op2":
        raise NastranError(
            f"{where}: OP2: the binary OP2 output is not read; give the F06 (the modes printed with "
            f"DISP(PRINT)=ALL, the aerodynamic points with PARAM,OPPHIPA,1) or MSC's HDF5 output (.h5)")
    if path.suffix.lower() in (".h5", ".hdf5"):
        raise NastranError(f"{where}: HDF5: an HDF5 results file is not a deck; give it as the modes file")
