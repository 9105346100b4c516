"""Parameter sets: human-editable CSV files of anthropometric norms (thesis §6.2.4).

A set file is plain CSV with ``# key: value`` metadata lines on top; ``params/README.md``
describes the format for researchers. ``load_parameter_set`` reads the whole file, checks
every cell, and only then returns an immutable ``ParameterSet``; any problem raises
``ParameterFileError`` naming the file, line, column and problem. Nothing is evaluated:
cells are only ever parsed as text or as decimal numbers.
"""
from __future__ import annotations

import csv
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Iterable, Mapping

import pandas as pd

from . import measures
from .errors import MeasurementError, ParameterFileError, PrototypeAssetError
from .measures.vectors import parse_axis
from .paths import params_dir, prototype_dir
from .symmetry import SIDES, side_of


def _shipped_landmark_names() -> tuple[str, ...]:
    """The landmark names of the shipped prototypes: column ``name`` of ``landmarks.csv``."""
    path = prototype_dir() / "landmarks.csv"
    try:
        with open(path, encoding="utf-8", newline="") as f:
            rows = csv.DictReader(line for line in f if not line.startswith("#"))
            return tuple(r["name"] for r in rows)
    except (OSError, KeyError) as e:
        raise PrototypeAssetError(f"{path}: cannot read the landmark names ({e})") from None


#: Landmark names the prototypes carry (the character's own left/right: ``_l`` / ``_r``).
LANDMARK_NAMES = _shipped_landmark_names()

METHODS = ("exact", "ratio")
SYMMETRIES = ("none", "left-to-right", "right-to-left")

REQUIRED_COLUMNS = ("name", "landmark1", "landmark2", "type", "mean", "sd")
OPTIONAL_COLUMNS = ("axis", "unit", "mean2", "sd2", "source", "landmark3", "landmark4",
                    "description", "notes")
REQUIRED_META = ("name", "method")
SINGLE_META = ("name", "method", "base", "symmetry", "sex")
MULTILINE_COLUMNS = ("source", "description", "notes")
SIDE = "{s}"
_NAME_RE = re.compile(r"^[A-Za-z0-9_.'{}\-]+$")
_META_RE = re.compile(r"^#\s*([A-Za-z][A-Za-z0-9_\- ]*?)\s*:\s*(.*?)\s*$")
_LINE_BREAK = re.compile(r"\r\n|\r|\n")
_DECIMAL_RE = re.compile(r"^[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)$")
#: Bounds on a set file, checked before the work they would cost: bytes read, measurement
#: rows, characters per cell (and metadata value) and per row.
MAX_FILE_BYTES = 1_000_000
MAX_ROWS = 2_000
MAX_CELL_CHARS = 2_000
MAX_LINE_CHARS = 20_000


@dataclass(frozen=True, eq=False)
class ParameterSet:
    """One loaded, validated parameter set (immutable).

    ``measurements`` has one row per measurement after side expansion (``ex_{s}`` becomes an
    ``_l`` row and an ``_r`` row), indexed by the expanded name, with columns
    ``base_name, side, type, landmark1, landmark2, landmark3, landmark4, axis, axis_sign,
    unit, mean, sd, helper, source, description, line``. For ``ratio`` rows landmark1 and
    landmark2 hold the numerator and denominator measurement names. ``helper`` rows (no mean
    and sd) are building blocks for ratios and are not reported. ``axis_sign`` is -1 on the
    mirrored (right) copy of a bilateral row measured along x.
    """

    name: str
    path: Path | None
    meta: Mapping[str, str]
    method: str
    base: str | None
    symmetry: str
    measurements: pd.DataFrame = field(repr=False)

    @property
    def parameters(self) -> pd.DataFrame:
        """The reported rows (helpers left out)."""
        return self.measurements[~self.measurements["helper"]]

    @property
    def landmarks(self) -> tuple[str, ...]:
        """Landmark names the set refers to, in first-use order."""
        m = self.measurements
        out: dict[str, None] = {}
        on_landmarks = ~m["type"].map(lambda t: measures.get(t).of_measurements)
        for col in ("landmark1", "landmark2", "landmark3", "landmark4"):
            for named, v in zip(on_landmarks, m[col]):
                if named and isinstance(v, str) and v:
                    out[v] = None
        return tuple(out)

    population = property(lambda self: self.meta.get("population", ""))
    sex = property(lambda self: self.meta.get("sex", ""))
    age = property(lambda self: self.meta.get("age", ""))
    source = property(lambda self: self.meta.get("source", ""))
    citation = property(lambda self: self.meta.get("citation", ""))

    def __len__(self) -> int:
        return int((~self.measurements["helper"]).sum())

    def __repr__(self) -> str:
        return (f"ParameterSet({self.name!r}, {len(self)} parameters, method={self.method!r}, "
                f"path={str(self.path) if self.path else None!r})")


# ----------------------------------------------------------------------------- shipped sets
def list_parameter_sets() -> list[str]:
    """Names of the shipped parameter sets (the ``*.csv`` files in ``params_dir()``)."""
    d = params_dir()
    return sorted(p.stem for p in d.glob("*.csv")) if d.is_dir() else []


def parameter_set_path(name: str) -> Path:
    """Path of a shipped set by name; ``ParameterFileError`` if there is none."""
    p = params_dir() / f"{name}.csv"
    if not p.is_file():
        raise ParameterFileError(name, None, None,
                                 "no such shipped parameter set (available: "
                                 + ", ".join(list_parameter_sets()) + ")")
    return p


def parameter_set_file(path_or_name) -> Path:
    """The file a set is read from: a shipped set's name (``"3dfn-european-female"``) or a
    path to a CSV file. An unknown name raises ParameterFileError listing the shipped sets;
    a name that is not a str or path-like, TypeError."""
    if isinstance(path_or_name, Path):
        return path_or_name
    if not isinstance(path_or_name, (str, os.PathLike)):
        raise TypeError("a parameter set is named by a str (a shipped set's name or a path) "
                        f"or a pathlib.Path, not {type(path_or_name).__name__}")
    s = os.fspath(path_or_name)
    if "\0" in s:
        raise ParameterFileError(repr(s), None, None, "a file name cannot contain a NUL character")
    if "/" not in s and "\\" not in s and not s.lower().endswith(".csv"):
        p = params_dir() / f"{s}.csv"
        try:
            if p.is_file():
                return p
            if not Path(s).exists():
                return parameter_set_path(s)  # raises with the list of shipped sets
        except OSError as e:                  # e.g. a name longer than the system allows
            raise ParameterFileError(s[:80], None, None,
                                     f"cannot read file: {e.strerror or e}") from None
    return Path(s)


def load_parameter_set(path_or_name, known_landmarks: Iterable[str] | None = None
                       ) -> ParameterSet:
    """Load a set by shipped name (``"3dfn-european-female"``) or by file path.

    ``known_landmarks``: the landmark names a model has (an iterable of names, or a
    DataFrame/Series whose index holds them); default ``LANDMARK_NAMES``. Every landmark a
    row names must be among them.
    """
    path = parameter_set_file(path_or_name)
    if known_landmarks is None:
        known = frozenset(LANDMARK_NAMES)
    elif hasattr(known_landmarks, "index") and not isinstance(known_landmarks, (list, tuple)):
        known = frozenset(map(str, known_landmarks.index))
    else:
        known = frozenset(map(str, known_landmarks))
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)
    except (OSError, ValueError) as e:       # ValueError: a NUL in a Path's name
        raise ParameterFileError(repr(str(path)) if isinstance(e, ValueError) else path, None,
                                 None, f"cannot read file: {getattr(e, 'strerror', None) or e}"
                                 ) from None
    if len(raw) > MAX_FILE_BYTES:
        raise ParameterFileError(path, None, None, f"file is larger than {MAX_FILE_BYTES} bytes; "
                                                   "a parameter set is a small table")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = raw[:e.start].count(b"\n") + 1
        raise ParameterFileError(path, line, None, "not UTF-8 text") from None
    return _Parser(path, text, known).parse()


def load_parameter_sets(spec, known_landmarks: Iterable[str] | None = None
                        ) -> list[ParameterSet]:
    """A name, a path, a ``ParameterSet`` or a list of these -> list of ``ParameterSet``.

    Anything else (a number, a dict, a list holding one) is a ``TypeError`` saying so."""
    if spec is None:
        return []
    one = (str, Path, ParameterSet)
    items = [spec] if isinstance(spec, one) else spec
    if not isinstance(items, (list, tuple)) or not all(isinstance(it, one) for it in items):
        bad = spec if not isinstance(items, (list, tuple)) else \
            next(it for it in items if not isinstance(it, one))
        raise TypeError("parameter sets are given as a shipped set's name, a path, a "
                        f"ParameterSet or a list of these, not {type(bad).__name__}")
    return [it if isinstance(it, ParameterSet) else load_parameter_set(it, known_landmarks)
            for it in items]


# ----------------------------------------------------------------------------- parser
class _Parser:
    def __init__(self, path: Path, text: str, known: frozenset):
        self.path = path
        self.text = text
        self.known = known

    def err(self, line, column, problem):
        return ParameterFileError(self.path, line, column, problem)

    # -- file structure ----------------------------------------------------------
    def _records(self):
        """(line, text) of each logical line: a physical line, or several joined by "\n"
        while a quoted cell is open (a quoted cell may hold line breaks, as spreadsheets
        write them). Comment and blank lines are only recognised outside quotes."""
        lines = _LINE_BREAK.split(self.text)     # as editors count lines (not U+2028 …)
        i = 0
        while i < len(lines):
            start, text = i + 1, lines[i]
            i += 1
            if text.strip().startswith("#") or not text.strip():
                yield start, text
                continue
            quotes = text.count('"')
            while quotes % 2 and len(text) <= MAX_LINE_CHARS:
                if i == len(lines):
                    raise self.err(start, None, "a quoted cell opened on this line is never "
                                                "closed (a cell's closing \" is missing)")
                text += "\n" + lines[i]
                quotes += lines[i].count('"')
                i += 1
            if len(text) > MAX_LINE_CHARS:
                raise self.err(start, None, f"row is longer than {MAX_LINE_CHARS} characters")
            yield start, text

    def _cells(self, no: int, text: str, delim: str) -> list[str]:
        try:
            return next(csv.reader([text], delimiter=delim))
        except csv.Error as e:
            raise self.err(no, None, f"not a CSV row ({e})") from None

    def parse(self) -> ParameterSet:
        meta: dict[str, str] = {}
        meta_line: dict[str, int] = {}
        header = None
        rows: list[tuple[int, list[str]]] = []
        delim = ","
        for no, raw in self._records():
            s = raw.strip()
            if not s:
                continue
            if s.startswith("#"):
                if header is None:
                    m = _META_RE.match(s)
                    if m:
                        key = m.group(1).strip().lower().replace(" ", "_").replace("-", "_")
                        val = m.group(2)
                        if len(val) > MAX_CELL_CHARS:
                            raise self.err(no, None, f"metadata '{key}' is longer than "
                                                     f"{MAX_CELL_CHARS} characters")
                        if key in meta:
                            if key in SINGLE_META:
                                raise self.err(no, None, f"metadata '{key}' given twice "
                                                         f"(first on line {meta_line[key]})")
                            meta[key] = meta[key] + "\n" + val
                        else:
                            meta[key], meta_line[key] = val, no
                continue
            if header is None:
                if "," not in s and ";" in s:
                    delim = ";"
                header = (no, [c.strip().lower() for c in self._cells(no, raw, delim)])
                continue
            if len(rows) == MAX_ROWS:
                raise self.err(no, None, f"more than {MAX_ROWS} measurement rows; split the "
                                         "set into several files")
            cells = [c.strip() for c in self._cells(no, raw, delim)]
            rows.append((no, cells))
        if header is None:
            raise self.err(None, None, "no header row (expected columns: "
                           + ", ".join(REQUIRED_COLUMNS) + ", …)")
        cols = self._check_header(*header)
        for key in REQUIRED_META:
            if not meta.get(key, "").strip():
                raise self.err(None, None, f"missing metadata line '# {key}: …'")
        method = meta["method"].strip().lower()
        if method not in METHODS:
            raise self.err(meta_line["method"], None,
                           f"method must be one of {', '.join(METHODS)}, not {method!r}")
        symmetry = meta.get("symmetry", "none").strip().lower() or "none"
        if symmetry not in SYMMETRIES:
            raise self.err(meta_line.get("symmetry"), None,
                           f"symmetry must be one of {', '.join(SYMMETRIES)}, not {symmetry!r}")
        base = meta.get("base", "").strip() or None
        if method == "exact" and base:
            raise self.err(meta_line["base"], None, "'base' is only used with method: ratio")
        if method == "ratio" and not base:
            raise self.err(meta_line["method"], None,
                           "method: ratio needs a '# base: <measurement name>' line")
        if not rows:
            raise self.err(header[0], None, "no measurement rows after the header")
        records = []
        for no, cells in rows:
            records.extend(self._row(no, cells, cols, header[1]))
        self._check_names(records)
        self._check_refs(records, method, base, meta_line)
        df = pd.DataFrame.from_records(records).set_index("name")
        df.index.name = "name"
        types = df["type"].map(measures.get)
        if method == "ratio":
            normalised = types.map(lambda t: t.length) & (df.index != base)
            bad = normalised & ~df["unit"].isin(["ratio", ""])
            if bad.any():
                r = df[bad].iloc[0]
                raise self.err(int(r["line"]), "unit",
                               f"with method: ratio, length rows are in units of the base "
                               f"'{base}': unit must be 'ratio' or empty, not {r['unit']!r}")
            df.loc[normalised, "unit"] = "ratio"
        empty = df["unit"] == ""
        df.loc[empty, "unit"] = types[empty].map(lambda t: t.unit)
        name = meta["name"].strip()
        return ParameterSet(name=name, path=self.path, meta=MappingProxyType(dict(meta)),
                            method=method, base=base, symmetry=symmetry, measurements=df)

    def _check_header(self, no: int, names: list[str]) -> dict[str, int]:
        cols: dict[str, int] = {}
        for i, c in enumerate(names):
            if not c:
                raise self.err(no, None, f"header cell {i + 1} is empty")
            if c in cols:
                raise self.err(no, c, "column appears twice in the header")
            if c not in REQUIRED_COLUMNS and c not in OPTIONAL_COLUMNS:
                raise self.err(no, c, "unknown column (known: "
                               + ", ".join(REQUIRED_COLUMNS + OPTIONAL_COLUMNS) + ")")
            cols[c] = i
        for c in REQUIRED_COLUMNS:
            if c not in cols:
                raise self.err(no, c, "required column is missing from the header")
        return cols

    # -- one row -------------------------------------------------------------------
    def _row(self, no: int, cells: list[str], cols: dict[str, int], header: list[str]):
        if len(cells) > len(header) and any(cells[len(header):]):
            raise self.err(no, None, f"{len(cells)} cells but the header has {len(header)}")
        for c, v in zip(header, cells):
            if len(v) > MAX_CELL_CHARS:
                raise self.err(no, c, f"cell is longer than {MAX_CELL_CHARS} characters")
            if "\n" in v and c not in MULTILINE_COLUMNS:
                raise self.err(no, c, "a quoted cell here runs over several lines; only "
                               + ", ".join(MULTILINE_COLUMNS) + " cells may hold line breaks "
                               "(is a closing \" missing?)")

        def cell(c):
            i = cols.get(c)
            return cells[i] if i is not None and i < len(cells) else ""

        name = cell("name")
        if not name:
            raise self.err(no, "name", "empty")
        if not _NAME_RE.match(name) or (SIDE not in name and ("{" in name or "}" in name)):
            raise self.err(no, "name", f"{name!r}: use letters, digits, _ . - ' and {SIDE}")
        typ = cell("type").lower()
        try:
            t = measures.get(typ)
        except MeasurementError as e:
            raise self.err(no, "type", str(e)) from None

        def err(column, problem):
            return self.err(no, column, problem)

        l1, l2, l3, l4 = (cell(c) for c in ("landmark1", "landmark2", "landmark3", "landmark4"))
        for c, v in (("landmark1", l1), ("landmark2", l2)):
            if not v:
                raise err(c, "empty" + (f" ({typ} rows name a measurement here)"
                                        if t.of_measurements else ""))
        for c, v in (("landmark3", l3), ("landmark4", l4)):
            if v and c not in t.landmark_columns:
                users = [n for n, u in measures.TYPES.items() if c in u.landmark_columns]
                raise err(c, f"only {', '.join(users)} rows use landmark3/landmark4, not {typ}")
        t.check_row(cell, err)
        axis = cell("axis").lower()
        if t.axis == "required" and not axis:
            raise err("axis", f"{typ} needs an axis (x, y or z)")
        if t.axis == "none" and axis:
            raise err("axis", f"{typ} takes no axis (got {axis!r})")
        if axis:
            try:
                parse_axis(axis)
            except MeasurementError:
                raise err("axis", f"{axis!r}: must be x, y or z (or -x, -y, -z)") from None
            if t.axis == "plane" and axis.startswith(("-", "+")):
                axis = axis[1:]          # a plane's normal: its sign does not matter
        unit = cell("unit").lower()
        if unit and unit != t.unit and not (unit == "ratio" and t.length):
            raise err("unit", f"{typ} is measured in {t.unit}, not {unit!r}")
        mean, sd = self._num(no, "mean", cell("mean")), self._num(no, "sd", cell("sd"))
        mean2, sd2 = self._num(no, "mean2", cell("mean2")), self._num(no, "sd2", cell("sd2"))
        helper = mean is None and sd is None
        if mean is None and sd is not None:
            raise self.err(no, "mean", "empty while sd is given")
        if sd is None and mean is not None:
            raise self.err(no, "sd", "empty while mean is given")
        for c, v in (("sd", sd), ("sd2", sd2)):
            if v is not None and v <= 0:
                raise self.err(no, c, f"standard deviation must be > 0, got {v:g}")
        if (mean2 is None) != (sd2 is None):
            raise self.err(no, "sd2" if sd2 is None else "mean2",
                           "mean2 and sd2 go together: give both or neither")
        if helper and mean2 is not None:
            raise self.err(no, "mean2", "given while mean and sd are empty")
        for c, v in (("mean", mean), ("mean2", mean2)):
            if v is not None:
                t.check_mean(v, c, err)
        bilateral = any(SIDE in v for v in (name, l1, l2, l3, l4))
        if bilateral:
            self._check_sides(no, t, dict(landmark1=l1, landmark2=l2, landmark3=l3,
                                                landmark4=l4))
        if mean2 is not None and not bilateral:
            raise self.err(no, "mean2", "mean2/sd2 are the right side of a bilateral row "
                           f"(one whose landmarks use {SIDE}); this row is not bilateral")
        base = dict(base_name=name, type=typ, axis=axis, unit=unit, helper=helper,
                    source=cell("source"), description=cell("description") or cell("notes"),
                    line=no)
        out = []
        sides = (("l", mean, sd, 1.0), ("r", mean if mean2 is None else mean2,
                                        sd if sd2 is None else sd2, -1.0)) if bilateral \
            else (("", mean, sd, 1.0),)
        for side, m, s, mirror in sides:
            rec = dict(base)
            rec["name"] = (name.replace(SIDE, side) if SIDE in name
                           else (f"{name}_{side}" if side else name))
            rec["side"] = side
            for key, v in (("landmark1", l1), ("landmark2", l2), ("landmark3", l3),
                           ("landmark4", l4)):
                rec[key] = v.replace(SIDE, side) if side else v
            rec["mean"] = math.nan if m is None else m
            rec["sd"] = math.nan if s is None else s
            # The right copy of a bilateral row is measured mirrored (x -> -x), so the row's
            # numbers, written as on the character's left side, apply to both sides.
            rec["axis_sign"] = mirror if (t.mirror_x and axis.lstrip("+-") == "x") else 1.0
            if not t.of_measurements:
                for key in ("landmark1", "landmark2", "landmark3", "landmark4"):
                    v = rec[key]
                    if v and v not in self.known:
                        hint = ""
                        if side_of(v) or any(f"{v}_{x}" in self.known for x in SIDES):
                            hint = f" (bilateral landmarks take _l/_r or {SIDE})"
                        raise self.err(no, key, f"unknown landmark {v!r}{hint}")
                if rec["landmark1"] == rec["landmark2"] and len(t.landmark_columns) == 2:
                    raise self.err(no, "landmark2", "same landmark as landmark1")
            out.append(rec)
        return out

    def _num(self, no: int, column: str, text: str):
        """A cell as a plain decimal (``-2.66``, ``31``, ``.5``), None if empty; anything
        ``float()`` would also take (``2_66``, ``1e3``, ``inf``, ``nan``) is refused."""
        if text == "" or text.lower() in ("none", "na", "n/a"):
            return None
        if text.lower().lstrip("+-") in ("inf", "infinity", "nan"):
            raise self.err(no, column, f"{text!r} is not a finite number")
        if not _DECIMAL_RE.match(text):
            raise self.err(no, column, f"{text!r} is not a number (write a plain decimal such "
                                       "as 2.66 or -0.5: no exponent, no _ or ,)")
        v = float(text)
        if not math.isfinite(v):
            raise self.err(no, column, f"{text!r} is not a finite number")
        return v

    def _check_sides(self, no: int, t, refs: dict) -> None:
        """A ``{s}`` row is copied for the left and the right side: at least one of its
        landmarks (or, for ratios, measurements) must take the side, and none may be
        fixed to one side (its copy would measure the wrong side with a flipped sign)."""
        if not any(SIDE in v for v in refs.values()):
            raise self.err(no, "name", f"uses {SIDE} but none of its landmarks does, so its "
                           "left and right copies would be the same measurement; name the "
                           f"bilateral landmarks with {SIDE} (ex_{SIDE}) or drop {SIDE}")
        if t.of_measurements:
            return
        for c, v in refs.items():
            if v and SIDE not in v and side_of(v):
                raise self.err(no, c, f"{v!r} is on one side, but a {SIDE} row is measured "
                               f"on both; write {v[:-2]}_{SIDE}, or write the row without "
                               f"{SIDE} for each side (naming _l and _r)")

    # -- whole-file checks ---------------------------------------------------------
    def _check_names(self, records):
        seen: dict[str, int] = {}
        for r in records:
            if r["name"] in seen:
                raise self.err(r["line"], "name", f"duplicate measurement name {r['name']!r} "
                                                  f"(first on line {seen[r['name']]})")
            seen[r["name"]] = r["line"]

    def _check_refs(self, records, method, base, meta_line):
        by_name = {r["name"]: r for r in records}
        used: set[str] = set()
        def of_measurements(r):
            return measures.get(r["type"]).of_measurements

        for r in records:
            if not of_measurements(r):
                continue
            for key in ("landmark1", "landmark2"):
                ref = r[key]
                t = by_name.get(ref)
                if t is None:
                    raise self.err(r["line"], key, f"ratio refers to unknown measurement {ref!r}")
                if of_measurements(t):
                    raise self.err(r["line"], key,
                                   f"ratio refers to {ref!r}, itself a ratio (refer to "
                                   "the measurements it divides instead)")
                used.add(ref)
            if r["landmark1"] == r["landmark2"]:
                raise self.err(r["line"], "landmark2", "numerator and denominator are the same")
        if method == "ratio":
            t = by_name.get(base)
            if t is None:
                raise self.err(meta_line["base"], None,
                               f"base {base!r} is not a measurement of this file")
            if not measures.get(t["type"]).length:
                lengths = [n for n, u in measures.TYPES.items() if u.length]
                raise self.err(meta_line["base"], None,
                               f"base {base!r} must be a length ({', '.join(lengths[:-1])} "
                               f"or {lengths[-1]}), not {t['type']}")
            used.add(base)
        for r in records:
            if r["helper"] and r["name"] not in used:
                raise self.err(r["line"], "mean", "mean and sd are empty, and no ratio (or "
                                                  "base) uses this measurement")
