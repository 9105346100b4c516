"""The thesis' Chapter 7 results, remade by strokes (issue 17): one session per variation.

    python tools/make_gallery.py            # writes notebooks/gallery/<table>-<variation>.json
    python tools/make_gallery.py --only 7.5-roman

Each variation is a recipe a user would follow: in a canonical view, a highlight stroke through
some landmarks as seen on the screen, then the new shape drawn relative to what is seen (the
current curve between the first and last highlighted landmarks, moved by so many mm). The
recipe is turned into pen strokes — (n, 2) points in the view's screen plane, mm, the
coordinates a canonical view's pen gives (``core/views.py``) — and applied through the
SketchTool exactly as the widget's pen applies them; no landmark coordinate is ever written.
Caricatures are the one exception the thesis makes (Figures 7.6-7.7): ``Model.caricature``.

Every session carries a ``gallery`` record: name, thesis table or figure, prototype, views
used (in the order first used), number of strokes (sketch operations), the final landmark positions (mm), which
``tests/test_gallery.py`` compares with a replay, and the definition's conditions as measured
when it was made (condition, value, threshold, before, ok). What defines each variation (the
measurement it must meet) is in ``notebooks/gallery/definitions.csv``, read by ``definitions``.
"""
from __future__ import annotations

import argparse
import csv
import re
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import msketch_widgets as msk  # noqa: E402
from msketch_widgets.core import views as V  # noqa: E402
from msketch_widgets.core.session import write_session  # noqa: E402

GALLERY = ROOT / "notebooks" / "gallery"
MEASUREMENTS = GALLERY / "measurements.csv"
DEFINITIONS = GALLERY / "definitions.csv"
PEN_STEP = 0.25   # mm between pen samples (a few points per mm, as a pen draws)


# ---- recipes ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Move:
    """The new place of a single highlighted landmark: a short dash drawn centred (du, dv) mm
    from where the landmark is seen (screen right, up)."""

    du: float
    dv: float


@dataclass(frozen=True)
class Reshape:
    """The new shape of the highlighted section: the curve as seen between the first and the
    last highlighted landmark, each named landmark's point moved by its (du, dv) mm (screen
    right, up; the others between them interpolated along the section, 0 at the first: the
    stroke starts on its anchor), plus a bump moving the section by up to ``bump`` (du, dv)
    mm, centred at ``at`` (a landmark of the section, or a fraction of its length),
    ``width`` wide (fraction of the length)."""

    moves: dict = field(default_factory=dict)
    bump: tuple = (0.0, 0.0)
    at: object = 0.5
    width: float = 0.25


@dataclass(frozen=True)
class Stroke:
    """One select-and-sketch operation: a highlight through the landmarks ``through`` (as
    seen in ``view``), then ``shape`` (Move or Reshape) drawn on the curve the tool
    designates."""

    view: str
    through: tuple
    shape: object


@dataclass(frozen=True)
class Variation:
    """A gallery entry: ``table`` (thesis table or figure), ``name``, ``prototype``, the
    strokes, and (caricatures) the ``caricature`` factor applied after them."""

    table: str
    name: str
    prototype: str
    strokes: tuple
    caricature: float | None = None

    @property
    def key(self) -> str:
        return f"{self.table}-{self.name}"


def seen(model, names, view) -> np.ndarray:
    """(k, 2) screen-plane positions (mm) of the named landmarks in ``view``."""
    return V.project(model.landmarks.loc[list(names)].to_numpy(), view)


def pen(points: np.ndarray) -> np.ndarray:
    """(n, 2) a polyline resampled every PEN_STEP mm, as a pen samples a drawn line."""
    s = np.r_[0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]
    t = np.linspace(0, s[-1], max(int(s[-1] / PEN_STEP), 8))
    return np.c_[np.interp(t, s, points[:, 0]), np.interp(t, s, points[:, 1])]


def highlight_stroke(model, view: str, names) -> np.ndarray:
    """(n, 2) a highlight: straight segments through the landmarks as seen (one landmark: a
    2 mm dash across it)."""
    P = seen(model, names, view)
    if len(P) == 1:
        P = P + np.array([[-1.0, 0.0], [1.0, 0.0]])
    return pen(P)


def section(model, curve: str, first: str, last: str, view: str, n: int = 400):
    """((n, 2) the curve as seen from ``first`` to ``last``, (n,) its parameters)."""
    c = model.harness[curve]
    uu = dict(zip(c.landmarks, c.landmark_u))
    u = np.linspace(uu[first], uu[last], n)
    return V.project(c.evaluate(u, model.control_points[c.cp]), view), u


def sketch_stroke(model, stroke: Stroke, selected, curve: str | None) -> np.ndarray:
    """(n, 2) the pen stroke of ``stroke.shape`` on the model as it is (the selection made)."""
    shape = stroke.shape
    if isinstance(shape, Move):
        c = seen(model, selected, stroke.view)[0] + (shape.du, shape.dv)
        return pen(c + np.array([[-1.5, 0.0], [1.5, 0.0]]))
    first, last = stroke.through[0], stroke.through[-1]
    uv, u = section(model, curve, first, last, stroke.view)
    c = model.harness[curve]
    uu = dict(zip(c.landmarks, c.landmark_u))
    s = np.r_[0, np.cumsum(np.linalg.norm(np.diff(uv, axis=0), axis=1))]
    t = s / s[-1]   # (n,) fraction of the section's length as seen
    at = {n: float(np.interp(uu[n], u, t) if u[-1] > u[0] else np.interp(-uu[n], -u, t))
          for n in selected}
    if shape.moves.get(first, (0, 0)) != (0, 0):
        raise ValueError(f"{first!r} is the anchor of the stroke: it stays put")
    keys = sorted({first: (0.0, 0.0), **shape.moves}.items(), key=lambda kv: at[kv[0]])
    ts = np.array([at[n] for n, _ in keys])
    d = np.array([m for _, m in keys], float)
    if last not in shape.moves:   # past the last named landmark the move fades to 0 at the end
        ts, d = np.r_[ts, 1.0], np.vstack([d, [0.0, 0.0]])
    move = np.c_[np.interp(t, ts, d[:, 0]), np.interp(t, ts, d[:, 1])]
    centre = at[shape.at] if isinstance(shape.at, str) else float(shape.at)
    bump = np.exp(-((t - centre) / shape.width) ** 2) * np.sin(np.pi * t) ** 2
    return pen(uv + move + bump[:, None] * np.asarray(shape.bump, float))


def apply_stroke(model, stroke: Stroke) -> None:
    """Highlight, then sketch, through the SketchTool (as the widget's pen does). Raises when
    the tool selects something else than the recipe names, or shortens the sketch."""
    tool = msk.SketchTool(model, stroke.view)
    selected = tool.highlight(highlight_stroke(model, stroke.view, stroke.through))
    if (selected[0], selected[-1]) != (stroke.through[0], stroke.through[-1]) and \
            (selected[-1], selected[0]) != (stroke.through[0], stroke.through[-1]):
        raise msk.SketchError(f"highlight through {list(stroke.through)} in {stroke.view} "
                              f"selected {selected}")
    with warnings.catch_warnings():
        warnings.simplefilter("error", msk.FoldWarning)
        tool.sketch(sketch_stroke(model, stroke, selected, tool.curve))


def make(variation: Variation):
    """The Model of a variation, made from its prototype by its strokes."""
    model = msk.Model(variation.prototype, params=population(variation.prototype))
    for stroke in variation.strokes:
        apply_stroke(model, stroke)
    if variation.caricature is not None:
        model.caricature(variation.caricature)
    return model


def population(prototype: str) -> str:
    """The shipped face norms of a prototype's sex (the report's and caricature's set)."""
    return f"3dfn-european-{prototype}"


def gallery_record(variation: Variation, model) -> dict:
    """The session's ``gallery`` metadata (see the module docstring)."""
    return {"name": variation.name, "table": variation.table,
            "prototype": variation.prototype,
            "views": list(dict.fromkeys(s.view for s in variation.strokes)),  # first use
            "strokes": len(variation.strokes),
            "caricature": variation.caricature,
            "landmarks": {n: [float(x) for x in p]
                          for n, p in zip(model.landmark_names, model.state.landmarks)}}


def session_path(variation: Variation) -> Path:
    return GALLERY / f"{variation.key}.json"


# ---- definitions: what each variation must measure ----------------------------------------------
_TEST = re.compile(r"^\s*(?P<name>[a-z][a-z0-9_]*)\s*(?P<op>[<>])\s*"
                   r"(?P<ref>mean|before)?\s*(?:(?P<sign>[+\-*])\s*)?"
                   r"(?P<num>\d+(?:\.\d+)?)?\s*(?P<sd>sd)?\s*$")


@dataclass(frozen=True)
class Condition:
    """``name op ref``: measurement ``name`` (a row of measurements.csv) above or below a
    threshold: a number, ``mean ± N sd`` (of the population row of that name) or
    ``before + N`` / ``before - N`` / ``before * N`` (the unedited prototype's value)."""

    name: str
    op: str
    ref: str | None
    sign: str | None
    number: float | None
    sd: bool
    text: str

    def threshold(self, before: float, norm) -> float:
        n = self.number or 0.0
        if self.ref is None:
            return n
        base = before if self.ref == "before" else norm[0]
        step = n * norm[1] if self.sd else n
        return {"+": base + step, "-": base - step, "*": base * n, None: base}[self.sign]

    def holds(self, value: float, threshold: float) -> bool:
        return value > threshold if self.op == ">" else value < threshold


def parse_condition(text: str, where: str) -> Condition:
    """One condition of the fixed grammar (``Condition``); ValueError naming ``where``."""
    m = _TEST.match(text)
    if m is None:
        ok = False
    elif m["ref"] is None:                       # a plain number
        ok = bool(m["num"]) and not m["sign"] and not m["sd"]
    elif m["ref"] == "mean":                     # mean, or mean ± N sd
        ok = (m["sign"] is None and not m["num"] and not m["sd"]) or \
            (m["sign"] in ("+", "-") and bool(m["num"]) and bool(m["sd"]))
    else:                                        # before, or before + N, - N, * N
        ok = (m["sign"] is None and not m["num"]) or (bool(m["sign"]) and bool(m["num"]))
        ok = ok and not m["sd"]
    if not ok:
        raise ValueError(f"{where}: cannot read {text!r} (NAME < or > NUMBER | mean ± N sd | "
                         "before + N | before - N | before * N)")
    return Condition(m["name"], m["op"], m["ref"], m["sign"],
                     float(m["num"]) if m["num"] else None, bool(m["sd"]), text.strip())


def definitions() -> dict:
    """{variation key: (row dict, [Condition])} from definitions.csv."""
    out = {}
    with open(DEFINITIONS, newline="", encoding="utf-8") as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    header, body = rows[0], rows[1:]
    for no, cells in enumerate(body, start=2):
        row = dict(zip(header, cells))
        where = f"{DEFINITIONS.name}:{row['table']}-{row['variation']}"
        out[f"{row['table']}-{row['variation']}"] = (
            row, [parse_condition(c, where) for c in row["defined_by"].split(";")])
    return out


def measurement_rows() -> list[dict]:
    """The rows of measurements.csv (columns as a parameter set's: name, landmark1..3, type,
    axis, description), in file order."""
    with open(MEASUREMENTS, newline="", encoding="utf-8") as f:
        lines = [ln for ln in f if ln.strip() and not ln.startswith("#")]
    return list(csv.DictReader(lines))


class Judge:
    """Measures a prototype's models with the rows of measurements.csv (the package's
    measure types, ``core/measure.py``) against the definitions."""

    def __init__(self, prototype: str):
        rest = msk.Model(prototype, params=population(prototype))
        self.prototype = rest.prototype
        self.names = {n: i for i, n in enumerate(rest.landmark_names)}
        self.rows = measurement_rows()
        self.norms = {r["parameter"]: (float(r["mean"]), float(r["sd"]))
                      for _, r in rest.report().iterrows()}
        self.rest = self.values(rest.state.landmarks, rest.vertices)

    def values(self, landmarks: np.ndarray, vertices: np.ndarray) -> dict:
        """{measurement: value} of (n_landmarks, 3) positions and (N, 3) vertices (for the
        surface rows), mm / deg / ratio."""
        from msketch_widgets.core import measure as ms
        P = lambda name: landmarks[self.names[name]]  # noqa: E731
        surface = None
        out = {}
        for r in self.rows:
            a, b, c, t, axis = (r["landmark1"], r["landmark2"], r["landmark3"], r["type"],
                                r["axis"] or None)
            if t == "shortest":
                v = ms.distance(P(a), P(b))
            elif t == "axial":
                v = ms.axial_distance(P(a), P(b), axis)
            elif t == "incline":
                v = ms.incline(P(a), P(b), axis)
            elif t == "angle":
                v = ms.angle_at(P(a), P(b), P(c), axis)
            elif t == "ratio":
                v = ms.ratio(out[a], out[b])
            elif t == "tangential":
                if surface is None:
                    body = self.prototype.groups["body"]
                    surface = ms.SurfaceGeodesic(vertices[body], self.prototype.body_faces)
                lv = self.prototype.landmarks["vertex"]
                v = surface.distance(int(lv[a]), int(lv[b]))
            else:
                raise ValueError(f"{MEASUREMENTS.name}: {r['name']}: unknown type {t!r}")
            out[r["name"]] = float(np.asarray(v).reshape(-1)[0])
        return out

    def judge(self, conditions, landmarks, vertices) -> list[dict]:
        """One dict per condition: condition, value, threshold, before, ok."""
        now = self.values(landmarks, vertices)
        out = []
        for c in conditions:
            norm = self.norms.get(c.name)
            if c.ref == "mean" and norm is None:
                raise ValueError(f"{c.text}: {population(self.prototype.name)} has no row "
                                 f"{c.name!r}")
            t = c.threshold(self.rest[c.name], norm)
            out.append({"condition": c.text, "value": now[c.name], "threshold": t,
                        "before": self.rest[c.name], "ok": c.holds(now[c.name], t)})
        return out


# ---- the variations ---------------------------------------------------------------------------------
F, M = "female", "male"


def eye(table, name, view, du, dv, proto=F):
    """Eye placement (Tables 7.1-7.3): the inner eye corner en, which carries the whole eye
    (thesis §7.3.1), highlighted alone and drawn (du, dv) mm away; its twin mirrors it."""
    return Variation(table, name, proto, (Stroke(view, ("en_l",), Move(du, dv)),))


def lids(upper=None, lower=None, crease=None):
    """Eye-shape strokes in the front view: the upper lid, the lower lid and the crease, each
    a Reshape of en -> ex (None: not drawn)."""
    out = []
    for mid, shape in (("ps_l", upper), ("pi_l", lower), ("crease_l", crease)):
        if shape is not None:
            out.append(Stroke("front", ("en_l", mid, "ex_l"), shape))
    return tuple(out)


def profile(first, last, shape):
    """One nose-profile stroke (Table 7.5) in the left view, the profile curve first -> last."""
    return Stroke("left", (first, last), shape)


def jaw(shape):
    """The jawline from the tragion to the chin (Table 7.8), front view."""
    return Stroke("front", ("t_l", "go_l", "gn"), shape)


def cheek(shape):
    """The cheekbone-to-temple line (Table 7.8), front view."""
    return Stroke("front", ("cheek_l", "zy_l", "ft_l"), shape)


# every table variation (left side drawn; the symmetric model mirrors it)
TABLES = [
    eye("7.1", "wide-set", "front", 2.0, 0.0),
    eye("7.1", "close-set", "front", -5.5, 0.0),
    eye("7.2", "high", "front", 0.0, 5.5),
    eye("7.2", "low", "front", 0.0, -5.5),
    eye("7.3", "deep-set", "left", 5.5, 0.0),          # left view: screen right is backward
    eye("7.3", "protruding", "left", -5.5, 0.0),
    Variation("7.4", "almond", F, lids(upper=Reshape({"ps_l": (0, -1.3), "ex_l": (0, 1.3)}),
                                       lower=Reshape({"pi_l": (0, 1.3)}))),
    Variation("7.4", "round", F, lids(upper=Reshape({"ps_l": (0, 2.0)}),
                                      lower=Reshape({"pi_l": (0, -2.0)}))),
    Variation("7.4", "upturned", F, lids(upper=Reshape({"ex_l": (0, 3.0)}))),
    Variation("7.4", "downturned", F, lids(upper=Reshape({"ex_l": (0, -3.0)}))),
    Variation("7.4", "single-eyelid", F, lids(crease=Reshape({"crease_l": (0, -3.4)}))),
    # nose profiles: one stroke each; screen left is forward in the left view
    Variation("7.5", "greek", F, (profile("g", "prn", Reshape({"n": (-2, 0), "se": (-2.5, 0)})),)),
    Variation("7.5", "roman", F, (profile("n", "prn", Reshape({"se": (-5, 0)}, bump=(-6.5, 0),
                                                             at=0.6, width=0.22)),)),
    Variation("7.5", "hawk", F, (profile("n", "sn", Reshape({"se": (-5, 0), "prn": (0, -3.5)},
                                                           bump=(-4.5, 0), at=0.42,
                                                           width=0.15)),)),
    Variation("7.5", "snub", F, (profile("se", "sn", Reshape({"prn": (2.6, 2.6)})),)),
    Variation("7.5", "turned-up", F, (profile("se", "sn", Reshape({"prn": (0, 3)}, bump=(2, 0),
                                                                 at=0.4, width=0.2)),)),
    Variation("7.5", "saddle", F, (profile("n", "prn", Reshape({"se": (3.5, 0)}, bump=(2.3, 0),
                                                              at=0.5, width=0.2)),)),
    Variation("7.5", "long", F, (profile("se", "sn", Reshape({"prn": (-4.6, -5.2)})),)),
    Variation("7.5", "flat", F, (profile("se", "sn", Reshape({"prn": (5.0, 0)})),)),
    # tip and nostrils, bottom view (screen right: the character's left; up: forward)
    Variation("7.6", "wide-base", F, (Stroke("bottom", ("sn", "sbal_l", "al_l"),
                                             Reshape({"al_l": (3, 0), "sbal_l": (1.5, 0)})),)),
    Variation("7.6", "narrow-base", F, (Stroke("bottom", ("sn", "sbal_l", "al_l"),
                                               Reshape({"al_l": (-4, 0),
                                                        "sbal_l": (-1.7, 0)})),)),
    Variation("7.6", "wide-nostrils", F, (Stroke("bottom", ("sbal_l",), Move(2.7, 0)),)),
    Variation("7.6", "narrow-nostrils", F, (Stroke("bottom", ("sbal_l",), Move(-3.2, 0)),)),
    Variation("7.6", "projecting-tip", F, (Stroke("bottom", ("prn",), Move(0, 4.5)),)),
    Variation("7.6", "retracted-tip", F, (Stroke("bottom", ("prn",), Move(0, -6)),)),
    # lips
    Variation("7.7", "full", F, (Stroke("left", ("sn", "li"),
                                        Reshape({"ls": (-2, 1.3), "sts": (0, 0),
                                                 "li": (-2, -2)})),)),
    Variation("7.7", "thin", F, (Stroke("left", ("sn", "li"),
                                        Reshape({"ls": (2, -2), "sts": (0, 0),
                                                 "li": (4.5, 5.2)})),)),
    Variation("7.7", "cupids-bow", F, (Stroke("front", ("ch_l", "ls"),
                                              Reshape({"cph_l": (0, 1.6), "ls": (0, -0.6)})),)),
    Variation("7.7", "no-cupids-bow", F, (Stroke("front", ("ch_l", "ls"),
                                                 Reshape({"cph_l": (0, -2.5)})),)),
    # face shapes: a jawline stroke and a cheekbone-to-temple stroke
    Variation("7.8", "square", F, (jaw(Reshape({"go_l": (8, -2.5)})),
                                   cheek(Reshape({"zy_l": (0, 0), "ft_l": (2.5, 0)})))),
    Variation("7.8", "round", F, (jaw(Reshape({"go_l": (6.5, 0), "gn": (0, 4)})),
                                  cheek(Reshape({"zy_l": (4, 0), "ft_l": (0, 0)})))),
    Variation("7.8", "heart", F, (jaw(Reshape({"go_l": (-7.5, 0)})),
                                  cheek(Reshape({"ft_l": (7.5, 0)})))),
    Variation("7.8", "oblong", F, (jaw(Reshape({"go_l": (0, -4), "gn": (0, -9)})),
                                   cheek(Reshape({"zy_l": (-4, 0), "ft_l": (0, 0)})))),
    Variation("7.8", "diamond", F, (jaw(Reshape({"go_l": (-4, 0)})),
                                    cheek(Reshape({"zy_l": (4, 0), "ft_l": (-4, 0)})))),
    Variation("7.8", "oval", F, (jaw(Reshape({"go_l": (-3, -1.5), "gn": (0, -12.5)})),
                                 cheek(Reshape({"zy_l": (2.2, 0), "ft_l": (0, 0)})))),
    # body types (Figure 7.5), front view
    Variation("fig7.5", "heavy-set", F, (
        Stroke("front", ("suprasternale", "thelion_l", "omphalion"),
               Reshape({"thelion_l": (10, 0)}, bump=(18, 0), at=0.75, width=0.2)),
        Stroke("front", ("trochanterion_l",), Move(14, 0)))),
    Variation("fig7.5", "feminine", M, (
        Stroke("front", ("stylion_l", "acromion_l"), Reshape({"acromion_l": (-13, -4)})),
        Stroke("front", ("trochanterion_l",), Move(15, 0)))),
    Variation("fig7.5", "masculine", F, (
        Stroke("front", ("stylion_l", "acromion_l"), Reshape({"acromion_l": (15, 4)})),
        Stroke("front", ("trochanterion_l",), Move(-10, 0)))),
]


def strokes_of(key: str) -> tuple:
    """The strokes of a table variation (to combine them into new faces)."""
    return next(v.strokes for v in TABLES if v.key == key)


def face(name, proto, *keys):
    """A new face (Figures 7.8-7.15): table recipes combined, each drawn on the face as it is
    by then."""
    return Variation("new", name, proto, sum((strokes_of(k) for k in keys), ()))


NEW_FACES = [
    face("a", F, "7.1-wide-set", "7.4-upturned", "7.5-snub", "7.7-full", "7.8-heart"),
    face("b", F, "7.2-low", "7.4-single-eyelid", "7.6-wide-base", "7.5-flat", "7.8-round"),
    face("c", F, "7.3-deep-set", "7.4-downturned", "7.5-roman", "7.7-thin", "7.8-oblong"),
    face("d", F, "7.1-close-set", "7.4-almond", "7.5-turned-up", "7.7-cupids-bow",
         "7.8-diamond"),
    face("e", M, "7.1-wide-set", "7.5-hawk", "7.6-narrow-base", "7.7-thin", "7.8-square"),
    face("f", M, "7.3-protruding", "7.4-round", "7.5-long", "7.7-full", "7.8-oval"),
    face("g", M, "7.2-high", "7.4-single-eyelid", "7.5-flat", "7.6-wide-nostrils",
         "7.8-round"),
    face("h", M, "7.3-deep-set", "7.5-greek", "7.6-projecting-tip", "7.7-no-cupids-bow",
         "7.8-heart"),
]
# beyond the two-stroke goal: heavy-set with its waist as well. On the female prototype
# iliocristale sits on the flank behind the middle of the body's depth there, so it is picked
# only from the back (or the side, where a stroke cannot widen); torso_side_l holds only it
# and trochanterion, and a stroke's anchor end stays put, so chest, waist and hips are three
# strokes.
HEAVY = strokes_of("fig7.5-heavy-set")
EXTRA = [Variation("fig7.5", "heavy-set-waist", F,
                   (HEAVY[0], Stroke("back", ("iliocristale_l",), Move(-10, 0)), HEAVY[1]))]
CARICATURES = [Variation("fig7.7", "caricature-female", F, (), caricature=1.5),
               Variation("fig7.7", "caricature-male", M, (), caricature=1.5)]
VARIATIONS: list[Variation] = TABLES + EXTRA + NEW_FACES + CARICATURES


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="*", help="variation keys (table-name) to make")
    args = ap.parse_args(argv)
    GALLERY.mkdir(parents=True, exist_ok=True)
    defs = definitions()
    judges = {}
    for v in VARIATIONS:
        if args.only and v.key not in args.only:
            continue
        model = make(v)
        judge = judges.setdefault(v.prototype, Judge(v.prototype))
        session = model.session()
        session["gallery"] = record = gallery_record(v, model)
        res = (judge.judge(defs[v.key][1], model.state.landmarks, model.vertices)
               if v.key in defs else [])
        record["definition"] = res
        write_session(session_path(v), session)
        verdict = "  ".join(f"{r['condition']}: {r['value']:.2f} vs {r['threshold']:.2f} "
                            f"{'ok' if r['ok'] else 'NOT MET'}" for r in res)
        print(f"{v.key:32s} {len(v.strokes):2d} strokes  {verdict}")


if __name__ == "__main__":
    main()
