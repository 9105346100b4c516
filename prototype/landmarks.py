"""Anthropometric landmark placement on the built prototypes (run by ``build.py``).

Every landmark is one body vertex chosen by a stated geometric rule, so the table can be
rebuilt and checked. Rules work on the character's left side (+X); right-side twins are the
left vertex's mirror twin. Farkas (1994) names; ``_l``/``_r`` is the character's own side.

Semantic regions come from the CC0 MakeHuman texture masks (lips, inside of the mouth, ears)
sampled at each vertex's UVs, and from the default rig (joint centres, skin weights).
"""
from __future__ import annotations

import io
import re

import numpy as np
import scipy.sparse as sp

from msketch_widgets.core.geometry import fit_sphere
from msketch_widgets.core.harness import section_loop

N_BODY = 13380


class Geometry:
    """Everything the rules look at, for one prototype's body (mm, +Y up, +Z front, +X left)."""

    def __init__(self, v, faces_body, mirror, uv, faces, uv_faces, masks, joints, weights,
                 joint_names, eye_vertices, eye_faces):
        import trimesh

        self.v = v[:N_BODY]
        self.mesh = trimesh.Trimesh(self.v, faces_body, process=False)
        self.normals = self.mesh.vertex_normals
        self.mirror = mirror[:N_BODY]
        self.midline = self.mirror == np.arange(N_BODY)
        self.masks = {k: self._sample(m, uv, faces, uv_faces) for k, m in masks.items()}
        self.joints = dict(zip(joint_names, joints))
        self.weights = weights[:N_BODY]
        self.joint_names = list(joint_names)
        self.eye_centre, self.eye_radius = fit_sphere(eye_vertices)
        near_eye = np.zeros(N_BODY, bool)
        for c in (self.eye_centre, self.eye_centre * [-1, 1, 1]):
            near_eye |= np.linalg.norm(self.v - c, axis=1) < self.eye_radius + 2.0
        # the outer skin: not the inside of the mouth, not the eye sockets
        self.outer = (self.masks["inside_mouth"] < 0.5) & ~near_eye
        self.head = self.v[:, 1] > self.joints["neck02"][1]
        e = self.mesh.edges_unique
        self.adjacency = sp.csr_matrix((np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]],
                                                              np.r_[e[:, 1], e[:, 0]])),
                                       shape=(N_BODY, N_BODY))
        self.opening, self.eyeball_seen = self._seen_between_lids(v, faces_body, eye_faces)

    def _seen_between_lids(self, v, faces_body, eye_faces):
        """Front-view x, y (n, 2) of the grid points where the left eye shows between the lids:
        ``(opening, eyeball)``; the opening adds the socket lining that touches the eyeball
        (body faces in front of its centre with every corner within 1.5 mm of its sphere)."""
        import trimesh

        c, r = self.eye_centre, self.eye_radius
        faces = np.vstack([faces_body, eye_faces])
        lining = (np.abs(np.linalg.norm(v[faces_body] - c, axis=2) - r) < 1.5).all(axis=1) & \
            (v[faces_body].mean(axis=1)[:, 2] > c[2])
        is_eye = np.r_[np.zeros(len(faces_body), bool), np.ones(len(eye_faces), bool)]
        is_open = is_eye | np.r_[lining, np.zeros(len(eye_faces), bool)]
        near = np.linalg.norm(v[faces].mean(axis=1) - c, axis=1) < 3 * r
        mesh = trimesh.Trimesh(v, faces[near], process=False)
        xs = np.arange(c[0] - 1.4 * r, c[0] + 1.4 * r, 0.3)
        ys = np.arange(c[1] - r, c[1] + r, 0.3)
        gx, gy = np.meshgrid(xs, ys)
        origins = np.c_[gx.ravel(), gy.ravel(), np.full(gx.size, c[2] + 100.0)]
        hit = mesh.ray.intersects_first(origins, np.tile([0.0, 0.0, -1.0], (len(origins), 1)))
        out = []
        for kind in (is_open, is_eye):
            seen = np.zeros(len(origins), bool)
            seen[hit >= 0] = kind[near][hit[hit >= 0]]
            if not seen.any():
                raise ValueError("the eyeball is not visible from the front")
            out.append(origins[seen, :2])
        return tuple(out)

    @staticmethod
    def _sample(image, uv, faces, uv_faces):
        """Texture mask value per body vertex: the largest over its face corners."""
        h, w = image.shape
        px = np.clip(np.rint(uv[:, 0] * (w - 1)).astype(int), 0, w - 1)
        py = np.clip(np.rint((1 - uv[:, 1]) * (h - 1)).astype(int), 0, h - 1)
        corner = image[py, px][uv_faces.ravel()]
        out = np.zeros(faces.max() + 1)
        np.maximum.at(out, faces.ravel(), corner)
        return out[:N_BODY]

    def part(self, pattern: str) -> np.ndarray:
        """(N_BODY,) skin weight summed over the joints whose name matches ``pattern``."""
        cols = [i for i, n in enumerate(self.joint_names) if re.fullmatch(pattern, n)]
        return np.asarray(self.weights[:, cols].sum(axis=1)).ravel()

    def pick(self, mask: np.ndarray, score: np.ndarray, what: str) -> int:
        """The vertex in ``mask`` with the largest ``score``."""
        idx = np.flatnonzero(mask)
        if not len(idx):
            raise ValueError(f"landmark rule found no candidate vertex: {what}")
        return int(idx[np.argmax(score[idx])])

    def nearest(self, mask: np.ndarray, point, what: str) -> int:
        return self.pick(mask, -np.linalg.norm(self.v - np.asarray(point), axis=1), what)


def load_mask(blob: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(blob)).convert("L"), float) / 255.0


# name -> (side, description, rule). Rules are evaluated in this order; later rules may use
# earlier landmarks. side: "m" midline, "b" bilateral (placed on the left, mirrored).
SPEC: dict[str, tuple[str, str, str]] = {}
RULES = {}


def landmark(name, side, description, rule):
    def register(fn):
        SPEC[name] = (side, description, rule)
        RULES[name] = fn
        return fn
    return register


@landmark("v", "m", "vertex: highest point of the head", "highest midline vertex")
def _v(g, L):
    return g.pick(g.midline, g.v[:, 1], "v")


FISSURE_RULE = ("rays along -Z every 0.3 mm find what shows between the lids in the front view: "
                "the {what}; the landmark is the body vertex touching the eyeball (within "
                "1.5 mm of its fitted sphere, front half) nearest, in the front view, to that "
                "area's {point} point")
CORNERS = "eyeball and the socket lining within 1.5 mm of it (the fissure's corners)"


@landmark("en", "b", "endocanthion: inner corner of the eye fissure",
          FISSURE_RULE.format(what=CORNERS, point="most medial"))
def _en(g, L):
    return _fissure_point(g, g.opening, lambda p: -p[:, 0])


@landmark("ex", "b", "exocanthion: outer corner of the eye fissure",
          FISSURE_RULE.format(what=CORNERS, point="most lateral"))
def _ex(g, L):
    return _fissure_point(g, g.opening, lambda p: p[:, 0])


@landmark("ps", "b", "palpebrale superius: highest point of the upper lid margin",
          FISSURE_RULE.format(what="eyeball", point="highest"))
def _ps(g, L):
    return _fissure_point(g, g.eyeball_seen, lambda p: p[:, 1])


@landmark("pi", "b", "palpebrale inferius: lowest point of the lower lid margin",
          FISSURE_RULE.format(what="eyeball", point="lowest"))
def _pi(g, L):
    return _fissure_point(g, g.eyeball_seen, lambda p: -p[:, 1])


def _fissure_point(g, pts, score):
    target = pts[np.argmax(score(pts))]
    c, r = g.eye_centre, g.eye_radius
    rel = g.v - c
    touching = (np.abs(np.linalg.norm(rel, axis=1) - r) < 1.5) & (rel[:, 2] > 0)
    return g.pick(touching, -np.linalg.norm(g.v[:, :2] - target, axis=1), "eye fissure")


def _eye_y(g, L):
    return 0.5 * (g.v[L["ps"], 1] + g.v[L["pi"], 1])


@landmark("g", "m", "glabella: most prominent midline point between the eyebrows",
          "most anterior outer midline vertex 5–40 mm above the eye fissure's mid-height")
def _g(g, L):
    y = _eye_y(g, L)
    return g.pick(g.outer & g.midline & (g.v[:, 1] > y + 5) & (g.v[:, 1] < y + 40),
                  g.v[:, 2], "g")


@landmark("prn", "m", "pronasale: most anterior point of the nose tip",
          "most anterior outer midline vertex 10–70 mm below the eye fissure's mid-height")
def _prn(g, L):
    y = _eye_y(g, L)
    return g.pick(g.outer & g.midline & (g.v[:, 1] < y - 10) & (g.v[:, 1] > y - 70),
                  g.v[:, 2], "prn")


@landmark("se", "m", "sellion: deepest point of the nasofrontal angle",
          "most posterior frontal-profile midline vertex between glabella and pronasale heights "
          "(profile: outer midline vertices in front of the eyeball centres)")
def _se(g, L):
    lo, hi = g.v[L["prn"], 1], g.v[L["g"], 1]
    return g.pick(_front_profile(g) & (g.v[:, 1] > lo + 5) & (g.v[:, 1] < hi),
                  -g.v[:, 2], "se")


def _front_profile(g):
    return g.outer & g.midline & (g.v[:, 2] > g.eye_centre[2])


@landmark("n", "m", "nasion: midline point of the nasal root at the nasofrontal suture",
          "frontal-profile midline vertex nearest the height halfway between sellion and glabella")
def _n(g, L):
    y = 0.5 * (g.v[L["se"], 1] + g.v[L["g"], 1])
    return g.pick(_front_profile(g), -np.abs(g.v[:, 1] - y), "n")


def _lips(g):
    return g.masks["lips"] >= 0.5


@landmark("ls", "m", "labiale superius: midpoint of the upper vermilion line",
          "highest midline lips-mask vertex")
def _ls(g, L):
    return g.pick(_lips(g) & g.midline, g.v[:, 1], "ls")


@landmark("li", "m", "labiale inferius: midpoint of the lower vermilion line",
          "lowest midline lips-mask vertex")
def _li(g, L):
    return g.pick(_lips(g) & g.midline, -g.v[:, 1], "li")


@landmark("sts", "m", "stomion superius: lowest point of the upper lip vermilion",
          "walking down the midline edges from labiale superius, the last vertex still facing "
          "forward (normal z > 0.3) before the lip turns under into the mouth")
def _sts(g, L):
    return _walk_midline(g, L["ls"], -1)


@landmark("sti", "m", "stomion inferius: highest point of the lower lip vermilion",
          "walking up the midline edges from labiale inferius, the last vertex still facing "
          "forward (normal z > 0.3)")
def _sti(g, L):
    return _walk_midline(g, L["li"], +1)


def _walk_midline(g, start: int, direction: int) -> int:
    """Follow midline edge neighbours up (+1) or down (-1) while the surface faces forward."""
    current = start
    while True:
        nb = [j for j in g.adjacency[current].indices
              if g.midline[j] and direction * (g.v[j, 1] - g.v[current, 1]) > 0]
        if not nb:
            return int(current)
        nxt = min(nb, key=lambda j: abs(g.v[j, 1] - g.v[current, 1]))
        if g.normals[nxt, 2] <= 0.3:
            return int(current)
        current = nxt


@landmark("sto", "m", "stomion: midpoint of the closed mouth's labial fissure",
          "the more anterior of stomion superius and inferius")
def _sto(g, L):
    return L["sts"] if g.v[L["sts"], 2] >= g.v[L["sti"], 2] else L["sti"]


@landmark("sn", "m", "subnasale: junction of the columella and the upper lip",
          "most posterior frontal-profile midline vertex between labiale superius and pronasale")
def _sn(g, L):
    return _deepest_profile_between(g, L["ls"], L["prn"], "sn")


def _deepest_profile_between(g, lower: int, upper: int, name: str) -> int:
    """The most posterior frontal-profile midline vertex strictly between the heights of
    vertices ``lower`` and ``upper``."""
    lo, hi = g.v[lower, 1], g.v[upper, 1]
    return g.pick(_front_profile(g) & (g.v[:, 1] > lo) & (g.v[:, 1] < hi), -g.v[:, 2], name)


@landmark("c'", "m", "columella: midpoint of the columella crest",
          "frontal-profile midline vertex nearest the point halfway between pronasale and subnasale")
def _c(g, L):
    mid = 0.5 * (g.v[L["prn"]] + g.v[L["sn"]])
    return g.nearest(_front_profile(g), mid, "c'")


@landmark("pg", "m", "pogonion: most anterior midpoint of the chin",
          "most anterior frontal-profile midline vertex 5–50 mm below labiale inferius")
def _pg(g, L):
    y = g.v[L["li"], 1]
    return g.pick(_front_profile(g) & (g.v[:, 1] < y - 5) & (g.v[:, 1] > y - 50),
                  g.v[:, 2], "pg")


@landmark("sl", "m", "sublabiale: deepest point of the labiomental fold",
          "most posterior frontal-profile midline vertex between labiale inferius and pogonion")
def _sl(g, L):
    return _deepest_profile_between(g, L["pg"], L["li"], "sl")


@landmark("me", "m", "menton: lowest point of the chin",
          "lowest outer midline head vertex no more than 25 mm behind pogonion")
def _me(g, L):
    p = g.v[L["pg"]]
    return g.pick(g.outer & g.midline & g.head & (g.v[:, 2] > p[2] - 25) & (g.v[:, 1] < p[1]),
                  -g.v[:, 1], "me")


@landmark("gn", "m", "gnathion: lowest, most anterior midline point of the chin",
          "outer midline vertex between pogonion and menton farthest along (0, -1, 1)/√2")
def _gn(g, L):
    lo, hi = g.v[L["me"], 1], g.v[L["pg"], 1]
    band = g.outer & g.midline & (g.v[:, 1] >= lo) & (g.v[:, 1] <= hi) & \
        (g.v[:, 2] > g.v[L["me"], 2] - 1)
    return g.pick(band, g.v[:, 2] - g.v[:, 1], "gn")


@landmark("op", "m", "opisthocranion: most posterior point of the head",
          "most posterior midline vertex above the eye fissure's mid-height")
def _op(g, L):
    return g.pick(g.midline & (g.v[:, 1] > _eye_y(g, L)), -g.v[:, 2], "op")


@landmark("tr", "m", "trichion: midpoint of the hairline",
          "frontal midline vertex nearest the height 60 % of the way from glabella up to vertex "
          "(hm08 has no hairline; a typical adult hairline height)")
def _tr(g, L):
    y = g.v[L["g"], 1] + 0.6 * (g.v[L["v"], 1] - g.v[L["g"], 1])
    return g.pick(_front_profile(g), -np.abs(g.v[:, 1] - y), "tr")


def _ear(g):
    return (g.masks["ears"] >= 0.5) & (g.v[:, 0] > 0)


@landmark("sa", "b", "superaurale: highest point of the ear", "highest ears-mask vertex")
def _sa(g, L):
    return g.pick(_ear(g), g.v[:, 1], "sa")


@landmark("sba", "b", "subaurale: lowest point of the ear lobe", "lowest ears-mask vertex")
def _sba(g, L):
    return g.pick(_ear(g), -g.v[:, 1], "sba")


@landmark("pa", "b", "postaurale: most posterior point of the ear",
          "most posterior ears-mask vertex")
def _pa(g, L):
    return g.pick(_ear(g), -g.v[:, 2], "pa")


@landmark("pra", "b", "preaurale: most anterior point of the ear, at the helix attachment",
          "most anterior ears-mask vertex in the upper half of the ear")
def _pra(g, L):
    mid = 0.5 * (g.v[L["sa"], 1] + g.v[L["sba"], 1])
    return g.pick(_ear(g) & (g.v[:, 1] > mid), g.v[:, 2], "pra")


@landmark("t", "b", "tragion: notch at the upper margin of the tragus",
          "most anterior ears-mask vertex within 8 mm of the ear's mid-height")
def _t(g, L):
    mid = 0.5 * (g.v[L["sa"], 1] + g.v[L["sba"], 1])
    return g.pick(_ear(g) & (np.abs(g.v[:, 1] - mid) < 8), g.v[:, 2], "t")


@landmark("eu", "b", "eurion: most lateral point of the head",
          "most lateral vertex above superaurale")
def _eu(g, L):
    return g.pick(g.head & (g.v[:, 1] > g.v[L["sa"], 1]) & (g.v[:, 0] > 0), g.v[:, 0], "eu")


@landmark("zy", "b", "zygion: most lateral point of the zygomatic arch",
          "most lateral outer head vertex in front of tragion, between the heights of "
          "subaurale and palpebrale inferius")
def _zy(g, L):
    band = g.outer & g.head & (g.v[:, 0] > 0) & ~_ear(g) & (g.v[:, 2] > g.v[L["t"], 2] + 3) & \
        (g.v[:, 1] < g.v[L["pi"], 1]) & (g.v[:, 1] > g.v[L["sba"], 1])
    return g.pick(band, g.v[:, 0], "zy")


@landmark("ch", "b", "cheilion: corner of the mouth", "most lateral lips-mask vertex")
def _ch(g, L):
    return g.pick(_lips(g) & (g.v[:, 0] > 0), g.v[:, 0], "ch")


@landmark("cph", "b", "crista philtri: peak of Cupid's bow on the upper vermilion line",
          "highest lips-mask vertex between 2 mm from the midline and halfway to cheilion")
def _cph(g, L):
    band = _lips(g) & (g.v[:, 0] > 2) & (g.v[:, 0] < 0.5 * g.v[L["ch"], 0])
    return g.pick(band, g.v[:, 1], "cph")


@landmark("go", "b", "gonion: most lateral point of the mandibular angle",
          "outer vertex skinned mostly (≥ 0.5) to the jaw joint, farthest from cheilion along "
          "(1, -1, -1)/√3: lateral, low and back")
def _go(g, L):
    jaw = g.outer & (g.part("jaw") >= 0.5) & (g.v[:, 0] > 0)
    return g.pick(jaw, (g.v - g.v[L["ch"]]) @ np.array([1.0, -1.0, -1.0]), "go")


@landmark("al", "b", "alare: most lateral point of the ala",
          "most lateral outer vertex between subnasale and pronasale heights, within 25 mm of "
          "the midline, whose normal points sideways (n_x > 0.8)")
def _al(g, L):
    band = g.outer & (g.v[:, 1] > g.v[L["sn"], 1]) & (g.v[:, 1] < g.v[L["prn"], 1]) & \
        (g.v[:, 0] > 0) & (g.v[:, 0] < 25) & (g.normals[:, 0] > 0.8)
    return g.pick(band, g.v[:, 0], "al")


@landmark("ac", "b", "alar curvature point: deepest point of the alar crease",
          "most posterior outer vertex within 8 mm of alare and no more lateral than it "
          "(al_x − 4 ≤ x ≤ al_x + 0.5)")
def _ac(g, L):
    a = g.v[L["al"]]
    near = g.outer & (np.linalg.norm(g.v - a, axis=1) < 8) & (g.v[:, 0] >= a[0] - 4) & \
        (g.v[:, 0] <= a[0] + 0.5)
    return g.pick(near, -g.v[:, 2], "ac")


@landmark("sbal", "b", "subalare: lower limit of the alar base, where it meets the lip",
          "lowest outer vertex not facing up (normal y ≤ 0.15: still the nose base, not the "
          "lip) with 0.4–0.9 of alare's x, from 4 mm below to 6 mm above subnasale")
def _sbal(g, L):
    al, sn = g.v[L["al"]], g.v[L["sn"]]
    band = g.outer & (g.normals[:, 1] <= 0.15) & (g.v[:, 0] > 0.4 * al[0]) & \
        (g.v[:, 0] < 0.9 * al[0]) & (g.v[:, 1] > sn[1] - 4) & (g.v[:, 1] < sn[1] + 6) & \
        (g.v[:, 2] > sn[2] - 15)
    return g.pick(band, -g.v[:, 1], "sbal")


@landmark("or", "b", "orbitale: lowest point on the lower margin of the orbit",
          "outer vertex nearest the point 10 mm below palpebrale inferius, on the front surface")
def _or(g, L):
    p = g.v[L["pi"]] + [0, -10, 0]
    front = g.outer & (g.normals[:, 2] > 0.3)
    return g.nearest(front & (np.abs(g.v[:, 0] - p[0]) < 3) & (np.abs(g.v[:, 1] - p[1]) < 3),
                     p + [0, 0, 50], "or")


@landmark("os", "b", "orbitale superius: highest point on the upper margin of the orbit",
          "most anterior outer vertex within 5 mm of palpebrale superius' x, 8–25 mm above it")
def _os(g, L):
    p = g.v[L["ps"]]
    band = g.outer & (np.abs(g.v[:, 0] - p[0]) < 5) & (g.v[:, 1] > p[1] + 8) & \
        (g.v[:, 1] < p[1] + 25)
    return g.pick(band, g.v[:, 2], "os")


@landmark("crease", "b", "deepest point of the upper eyelid crease (Model-Sketch, non-Farkas)",
          "most posterior outer vertex within 3 mm of palpebrale superius' x, between it and "
          "orbitale superius")
def _crease(g, L):
    p, top = g.v[L["ps"]], g.v[L["os"]]
    band = g.outer & (np.abs(g.v[:, 0] - p[0]) < 3) & (g.v[:, 1] > p[1] + 2) & \
        (g.v[:, 1] < top[1]) & (g.normals[:, 2] > 0)
    return g.pick(band, -g.v[:, 2], "crease")


@landmark("cheek", "b", "cheekbone bulge: most prominent point of the cheekbone (Model-Sketch)",
          "outer vertex 5–30 mm below orbitale and lateral to it farthest along (1, 0, 1)/√2")
def _cheek(g, L):
    o = g.v[L["or"]]
    band = g.outer & (g.v[:, 1] < o[1] - 5) & (g.v[:, 1] > o[1] - 30) & \
        (g.v[:, 0] > o[0]) & (g.v[:, 2] > g.v[L["t"], 2] + 10)
    return g.pick(band, g.v[:, 0] + g.v[:, 2], "cheek")


@landmark("ft", "b", "frontotemporale: most medial point on the temporal crest of the forehead",
          "most lateral forward-facing (normal z > 0.5) outer vertex at glabella height + 15 mm "
          "(±3), where the forehead turns into the temple")
def _ft(g, L):
    y = g.v[L["g"], 1] + 15
    band = g.outer & (np.abs(g.v[:, 1] - y) < 3) & (g.normals[:, 2] > 0.5) & (g.v[:, 0] > 0)
    return g.pick(band, g.v[:, 0], "ft")


# ---- body -------------------------------------------------------------------------------

def _side(g, pattern, threshold=0.5):
    return (g.part(pattern) >= threshold) & (g.v[:, 0] > 0)


@landmark("cervicale", "m", "cervicale: tip of the 7th cervical spinous process",
          "midline vertex behind the neck01 joint nearest its height (the rig's base of the "
          "neck, the C7/T1 level)")
def _cervicale(g, L):
    j = g.joints["neck01"]
    return g.pick(g.midline & (g.v[:, 2] < j[2]), -np.abs(g.v[:, 1] - j[1]), "cervicale")


@landmark("suprasternale", "m", "suprasternale: jugular notch, top of the sternum",
          "midline vertex in front of the clavicle joints nearest their height (the rig's "
          "clavicle heads are the sternoclavicular joints; the notch lies between them)")
def _suprasternale(g, L):
    j = g.joints["clavicle.L"]
    return g.pick(g.midline & (g.v[:, 2] > j[2]), -np.abs(g.v[:, 1] - j[1]), "suprasternale")


@landmark("omphalion", "m", "omphalion: centre of the navel",
          "most posterior front-facing midline vertex between the spine04 and spine02 joint "
          "heights (the spine joints are numbered from the neck down)")
def _omphalion(g, L):
    lo, hi = g.joints["spine04"][1], g.joints["spine02"][1]
    band = g.midline & (g.v[:, 2] > g.joints["spine03"][2]) & (g.v[:, 1] > lo) & (g.v[:, 1] < hi)
    return g.pick(band & (g.normals[:, 2] > 0.5), -g.v[:, 2], "omphalion")


@landmark("crotch", "m", "crotch: lowest midline point between the legs",
          "lowest midline vertex above knee height")
def _crotch(g, L):
    return g.pick(g.midline & (g.v[:, 1] > g.joints["lowerleg01.L"][1]), -g.v[:, 1], "crotch")


# ---- trunk: neck, shoulders, chest, waist, hips, buttocks (ANSUR II / ISO 7250-1 names) -----
# A girth's points lie on one level, a plane: each is picked among the level's vertices (the
# nearer end of every body edge the plane cuts), so it lies on the harness loop cut there.

def _level(g, origin, normal) -> np.ndarray:
    """(N_BODY,) bool: the vertices nearest the plane through ``origin`` (3,) mm with unit
    ``normal`` (3,): of every body edge the plane cuts, the end nearer to it."""
    d = (g.v - origin) @ normal
    e = g.mesh.edges_unique
    cut = e[np.sign(d[e[:, 0]]) != np.sign(d[e[:, 1]])]
    nearer = np.where(np.abs(d[cut[:, 0]]) <= np.abs(d[cut[:, 1]]), cut[:, 0], cut[:, 1])
    out = np.zeros(N_BODY, bool)
    out[nearer] = True
    return out


def _midline_on(g, origin, normal, front: bool, joint: str, what: str) -> int:
    """The midline vertex nearest the plane (``origin``, ``normal``), in front of ``joint``
    (``front``) or behind it (z compared with the joint's: the spine inside that level)."""
    z = g.joints[joint][2]
    side = (g.v[:, 2] > z) if front else (g.v[:, 2] < z)
    return g.pick(g.midline & side, -np.abs((g.v - origin) @ normal), what)


UP = np.array([0.0, 1.0, 0.0])
ON_LEVEL = "of the level's vertices (the nearer end of every body edge the plane cuts)"
TRUNK = r"(spine.*|pelvis\.L|root|breast\.L|clavicle\.L)"
NECK_LEVEL = ("the plane through the neck02 joint (mid-neck) across the neck (normal: neck01 "
              "-> neck02 joints, the harness' section:neck01)")


def _neck_level(g):
    """(origin, normal): the mid-neck plane, through neck02 across the neck01 bone."""
    return g.joints["neck02"], _unit(g.joints["neck02"] - g.joints["neck01"])


@landmark("neck_front", "m", "anterior neck point: front of the neck circumference at mid-neck "
          "(ANSUR II neck circumference level)",
          f"midline vertex in front of the neck02 joint nearest {NECK_LEVEL}")
def _neck_front(g, L):
    return _midline_on(g, *_neck_level(g), True, "neck02", "neck_front")


@landmark("neck_back", "m", "posterior neck point: back of the neck circumference at mid-neck",
          f"midline vertex behind the neck02 joint nearest {NECK_LEVEL}")
def _neck_back(g, L):
    return _midline_on(g, *_neck_level(g), False, "neck02", "neck_back")


@landmark("neck_side", "b", "lateral neck point at mid-neck: side of the neck circumference",
          f"most lateral neck vertex (skinned ≥ 0.5 to the neck joints) {ON_LEVEL}, the "
          f"level: {NECK_LEVEL}")
def _neck_side(g, L):
    return g.pick(_level(g, *_neck_level(g)) & _side(g, r"neck.*"), g.v[:, 0], "neck_side")


@landmark("neck_lateral", "b", "neck point, lateral: where the side of the neck's base meets "
          "the top line of the shoulder (ANSUR II shoulder length starts here)",
          f"most lateral vertex skinned ≥ 0.5 to the neck or upper spine {ON_LEVEL}, the "
          "level: the neck's base, the plane across the neck01 bone through cervicale (the "
          "harness' neck_loop)")
def _neck_lateral(g, L):
    _, across_neck = _neck_level(g)
    base = _level(g, g.v[L["cervicale"]], across_neck) & _side(g, r"(neck.*|spine01)")
    return g.pick(base, g.v[:, 0], "neck_lateral")


@landmark("axilla", "b", "axilla: apex of the armpit hollow, under the shoulder joint "
          "(ANSUR II axilla height)", "body vertex straight below the upperarm01 (shoulder) "
          "joint: within 10 mm of the vertical through it, the highest below it")
def _axilla(g, L):
    j = g.joints["upperarm01.L"]
    below = (np.linalg.norm((g.v - j)[:, [0, 2]], axis=1) < 10) & (g.v[:, 1] < j[1])
    return g.pick(below, g.v[:, 1], "axilla")


@landmark("deltoid", "b", "deltoid point: most lateral point of the deltoid muscle, at the "
          "axilla's level (ANSUR II bideltoid breadth)",
          f"vertex skinned ≥ 0.5 to the shoulder or upper arm {ON_LEVEL} within 150 mm of "
          "axilla, farthest outward (+X made perpendicular to the bone: the arm's outer "
          "side); the level: the plane across the upper arm (upperarm01 -> lowerarm01 "
          "joints) through axilla")
def _deltoid(g, L):
    j = g.joints["upperarm01.L"]
    axis = _unit(g.joints["lowerarm01.L"] - j)
    outward = _unit(np.array([1.0, 0.0, 0.0]) - axis[0] * axis)
    a = g.v[L["axilla"]]
    level = _level(g, a, axis) & _side(g, r"(shoulder01|upperarm.*)\.L") & \
        (np.linalg.norm(g.v - a, axis=1) < 150)
    return g.pick(level, g.v @ outward, "deltoid")


def _trunk_level(g, point) -> np.ndarray:
    """(N_BODY,) bool: the left trunk's vertices on the horizontal level through ``point``."""
    return _level(g, point, UP) & _side(g, TRUNK)


def _chest_point(g):
    """(3,) thelion's position by its rule (later in the table's order than the chest's)."""
    return g.v[_thelion(g, {})]


@landmark("chest_side", "b", "lateral chest point: side of the chest circumference, at the "
          "nipples' level (ANSUR II chest breadth)",
          f"most lateral torso vertex (skinned ≥ 0.5 to the spine, breast or clavicle) "
          f"{ON_LEVEL}, the level: horizontal through thelion")
def _chest_side(g, L):
    return g.pick(_trunk_level(g, _chest_point(g)), g.v[:, 0], "chest_side")


@landmark("chest_back", "m", "posterior chest point: back of the chest circumference, at the "
          "nipples' level (ANSUR II chest depth)",
          "midline vertex behind the spine01 joint nearest the horizontal level through "
          "thelion")
def _chest_back(g, L):
    return _midline_on(g, _chest_point(g), UP, False, "spine01", "chest_back")


@landmark("waist_side", "b", "lateral waist point: side of the waist circumference at the "
          "omphalion level (ANSUR II waist breadth, omphalion)",
          f"most lateral torso vertex {ON_LEVEL}, the level: horizontal through omphalion")
def _waist_side(g, L):
    return g.pick(_trunk_level(g, g.v[L["omphalion"]]), g.v[:, 0], "waist_side")


@landmark("waist_back", "m", "posterior waist point: back of the waist circumference at the "
          "omphalion level (ANSUR II waist depth, omphalion)",
          "midline vertex behind the spine03 joint nearest the horizontal level through "
          "omphalion")
def _waist_back(g, L):
    return _midline_on(g, g.v[L["omphalion"]], UP, False, "spine03", "waist_back")


@landmark("buttock_back", "b", "buttock point, posterior: the buttock's most protruding point "
          "(ANSUR II buttock depth and circumference), taken on the hip breadth level",
          f"most posterior vertex skinned ≥ 0.5 to the pelvis or thigh {ON_LEVEL}, the "
          "level: horizontal through trochanterion")
def _buttock_back(g, L):
    level = _level(g, g.v[_trochanterion(g, {})], UP) & _side(g, r"(pelvis|upperleg.*)\.L|root")
    return g.pick(level, -g.v[:, 2], "buttock_back")


@landmark("gluteal_fold", "b", "gluteal furrow point: lowest point of the crease under the "
          "buttock (ANSUR II gluteal furrow height)",
          "lowest vertex facing down and back (normal y < -0.5, z < 0) within 10 mm of "
          "buttock_back's x, behind the upperleg01 (hip) joint, between the knee (lowerleg01) "
          "joint's height and buttock_back's: the underside of the buttock ends at the furrow")
def _gluteal_fold(g, L):
    b = g.v[L["buttock_back"]]
    strip = (np.abs(g.v[:, 0] - b[0]) < 10) & (g.v[:, 1] < b[1]) & \
        (g.v[:, 1] > g.joints["lowerleg01.L"][1]) & (g.v[:, 2] < g.joints["upperleg01.L"][2]) & \
        (g.normals[:, 1] < -0.5) & (g.normals[:, 2] < 0)
    return g.pick(strip, -g.v[:, 1], "gluteal_fold")


@landmark("acromion", "b", "acromion: lateral tip of the shoulder's acromial process",
          "vertex within 70 mm of the upperarm01 (shoulder) joint farthest along (1, 2, 0)/√5 "
          "from it: the top outer corner of the shoulder")
def _acromion(g, L):
    j = g.joints["upperarm01.L"]
    near = (np.linalg.norm(g.v - j, axis=1) < 70) & (g.v[:, 0] > 0)
    return g.pick(near, (g.v - j) @ np.array([1.0, 2.0, 0.0]), "acromion")


def _unit(x: np.ndarray) -> np.ndarray:
    return x / np.linalg.norm(x)


def _forearm_axis(g) -> np.ndarray:
    """(3,) unit vector from the elbow (lowerarm01) to the wrist joint, left arm."""
    return _unit(g.joints["wrist.L"] - g.joints["lowerarm01.L"])


def _farthest_in_joint_plane(g, mask, joint, direction, reach, what) -> int:
    """The vertex of ``mask`` within 3 mm of the plane through ``joint`` (3,) across the
    forearm and within ``reach`` mm of it, farthest along ``direction`` (3,)."""
    axis = _forearm_axis(g)
    rel = g.v - joint
    band = mask & (np.abs(rel @ axis) < 3) & (np.linalg.norm(rel, axis=1) < reach)
    return g.pick(band, rel @ direction, what)


@landmark("radiale", "b", "radiale: top of the head of the radius, at the elbow",
          "arm vertex in the plane across the forearm (elbow -> wrist joints) through the "
          "lowerarm01 (elbow) joint, within 70 mm of it, farthest along the elbow's lateral "
          "axis (upper arm x forearm: the flexion axis, its end away from the body)")
def _radiale(g, L):
    elbow = g.joints["lowerarm01.L"]
    upper = _unit(elbow - g.joints["upperarm01.L"])
    flexion = _unit(np.cross(upper, _forearm_axis(g)))
    lateral = flexion if flexion[0] > 0 else -flexion
    return _farthest_in_joint_plane(g, _side(g, r"(upperarm|lowerarm).*\.L"), elbow, lateral,
                                    70, "radiale")


@landmark("stylion", "b", "stylion: tip of the radial styloid process at the wrist",
          "forearm or wrist vertex in the plane across the forearm through the wrist joint, "
          "within 60 mm of it, farthest toward the thumb (the wrist -> finger1-1 joint "
          "direction across the forearm: the radial side)")
def _stylion(g, L):
    wrist, axis = g.joints["wrist.L"], _forearm_axis(g)
    thumb = g.joints["finger1-1.L"] - wrist
    radial = _unit(thumb - (thumb @ axis) * axis)
    return _farthest_in_joint_plane(g, _side(g, r"(lowerarm.*|wrist)\.L", 0.3), wrist, radial,
                                    60, "stylion")


@landmark("dactylion", "b", "dactylion: tip of the middle finger",
          "vertex skinned mostly (>= 0.5) to the middle finger's last phalanx (finger3-3) "
          "farthest along that phalanx (finger3-2 -> finger3-3 joints)")
def _dactylion(g, L):
    tip = g.joints["finger3-3.L"]
    along = _unit(tip - g.joints["finger3-2.L"])
    return g.pick(_side(g, r"finger3-3\.L"), (g.v - tip) @ along, "dactylion")


@landmark("iliocristale", "b", "iliocristale: highest point of the iliac crest, at the side",
          "most lateral torso vertex within 10 mm of the height halfway between the spine04 and "
          "spine03 joints")
def _iliocristale(g, L):
    y = 0.5 * (g.joints["spine04"][1] + g.joints["spine03"][1])
    torso = (g.part(r"(spine.*|pelvis\.L|root)") >= 0.5) & (g.v[:, 0] > 0)
    return g.pick(torso & (np.abs(g.v[:, 1] - y) < 10), g.v[:, 0], "iliocristale")


@landmark("trochanterion", "b", "trochanterion: top of the greater trochanter",
          "most lateral hip/thigh vertex within 10 mm of the upperleg01 joint's height")
def _trochanterion(g, L):
    y = g.joints["upperleg01.L"][1]
    hip = (g.part(r"(upperleg.*|pelvis)\.L") >= 0.5) & (g.v[:, 0] > 0)
    return g.pick(hip & (np.abs(g.v[:, 1] - y) < 10), g.v[:, 0], "trochanterion")


@landmark("tibiale", "b", "tibiale: upper medial border of the tibia's head",
          "most medial leg vertex 10–25 mm below the lowerleg01 (knee) joint")
def _tibiale(g, L):
    y = g.joints["lowerleg01.L"][1]
    leg = _side(g, r"(upperleg|lowerleg).*\.L") & (g.v[:, 1] < y - 10) & (g.v[:, 1] > y - 25)
    return g.pick(leg, -g.v[:, 0], "tibiale")


@landmark("sphyrion", "b", "sphyrion: tip of the medial malleolus",
          "most medial leg or foot vertex within 8 mm of the foot (ankle) joint's height")
def _sphyrion(g, L):
    j = g.joints["foot.L"]
    ankle = _side(g, r"(lowerleg.*|foot)\.L", 0.3) & (np.abs(g.v[:, 1] - j[1]) < 8)
    return g.pick(ankle, -g.v[:, 0], "sphyrion")


@landmark("thelion", "b", "thelion: the nipple",
          "most anterior torso vertex between the breast and clavicle joint heights, more than "
          "30 mm from the midline")
def _thelion(g, L):
    lo = g.joints["breast.L"][1] - 150
    hi = g.joints["clavicle.L"][1]
    band = (g.v[:, 0] > 30) & (g.v[:, 1] > lo) & (g.v[:, 1] < hi) & \
        (g.part(r"(spine.*|breast\.L|clavicle\.L)") >= 0.5)
    return g.pick(band, g.v[:, 2], "thelion")


@landmark("floor", "b", "floor: lowest point of the sole under the heel",
          "lowest foot vertex behind the ankle joint")
def _floor(g, L):
    foot = _side(g, r"(foot|toe.*)\.L", 0.3) & (g.v[:, 2] < g.joints["foot.L"][2])
    return g.pick(foot, -g.v[:, 1], "floor")


# ---- limbs: girth levels, both sides of the elbow and knee, wrist, ankle, foot ------------
# Each is the body vertex nearest to an extreme point of a cross-section loop: the loop that
# harness.csv's ``section:`` row cuts through the loop's first landmark (across a bone: the
# joint -> child joint direction; leg girths are horizontal, as measured standing), so every
# landmark of a loop lies on it.

def _section_extreme(g, origin, normal, direction, what) -> int:
    """The left body vertex at the point farthest along ``direction`` (3,) of the
    cross-section loop through ``origin`` (3,) normal to the unit ``normal`` (3,), mm: of the
    vertices within 25 mm of that point, the one with the least |offset from the plane| +
    0.1 × distance to the point (the limbs' rows of vertices are 10-20 mm apart, so the
    nearest vertex may sit off the plane while a neighbour along the loop lies on it)."""
    origin, normal = np.asarray(origin, float), np.asarray(normal, float)
    loop = section_loop(g.mesh, origin, normal, what)
    point = loop[np.argmax(loop @ np.asarray(direction, float))]
    near = np.linalg.norm(g.v - point, axis=1)
    score = np.abs((g.v - origin) @ normal) + 0.1 * near
    return g.pick((g.v[:, 0] > 0) & (near < 25), -score, what)


def _bone_axis(g, joint: str, child: str) -> np.ndarray:
    """(3,) unit vector from ``joint`` to ``child`` (left side joint names)."""
    return _unit(g.joints[child] - g.joints[joint])


def _across(direction, axis: np.ndarray) -> np.ndarray:
    """(3,) unit part of ``direction`` (3,) normal to the unit ``axis`` (3,)."""
    d = np.asarray(direction, float)
    return _unit(d - (d @ axis) * axis)


def _upper_arm_axis(g) -> np.ndarray:
    return _bone_axis(g, "upperarm01.L", "upperarm02.L")


def _lower_arm_axis(g) -> np.ndarray:
    return _bone_axis(g, "lowerarm01.L", "lowerarm02.L")


def _outside_of_elbow(g) -> np.ndarray:
    """(3,) the shoulder -> elbow joint direction across the forearm bone: toward the outside
    of the elbow's bend (the olecranon, the extensor side of the forearm)."""
    return _across(g.joints["lowerarm01.L"] - g.joints["upperarm01.L"], _lower_arm_axis(g))


UP = np.array([0.0, 1.0, 0.0])
FRONT = np.array([0.0, 0.0, 1.0])
LATERAL = np.array([1.0, 0.0, 0.0])


@landmark("biceps", "b", "biceps point: front of the upper arm at the biceps circumference level",
          "vertex at the most forward point (+Z taken across the bone) of the section "
          "across the upper arm (upperarm01 -> upperarm02 joints) at the level halfway between "
          "acromion and radiale")
def _biceps(g, L):
    axis, shoulder = _upper_arm_axis(g), g.joints["upperarm01.L"]
    mid = 0.5 * (g.v[L["acromion"]] + g.v[L["radiale"]])
    on_bone = shoulder + ((mid - shoulder) @ axis) * axis
    return _section_extreme(g, on_bone, axis, _across(FRONT, axis), "biceps")


@landmark("triceps", "b", "triceps point: back of the upper arm at the biceps circumference level",
          "vertex at the most backward point (-Z taken across the bone) of the section "
          "across the upper arm (upperarm01 -> upperarm02 joints) through the biceps point")
def _triceps(g, L):
    axis = _upper_arm_axis(g)
    return _section_extreme(g, g.v[L["biceps"]], axis, -_across(FRONT, axis), "triceps")


@landmark("upperarm_lateral", "b", "outer side of the upper arm at the biceps circumference level",
          "vertex at the point of the section across the upper arm (upperarm01 -> upperarm02 "
          "joints) through the biceps point farthest lateral (+X taken across the bone)")
def _upperarm_lateral(g, L):
    axis = _upper_arm_axis(g)
    return _section_extreme(g, g.v[L["biceps"]], axis, _across(LATERAL, axis), "upperarm_lateral")


@landmark("upperarm_medial", "b", "inner side of the upper arm at the biceps circumference level",
          "vertex at the point of the section across the upper arm (upperarm01 -> upperarm02 "
          "joints) through the biceps point farthest medial (-X taken across the bone)")
def _upperarm_medial(g, L):
    axis = _upper_arm_axis(g)
    return _section_extreme(g, g.v[L["biceps"]], axis, -_across(LATERAL, axis), "upperarm_medial")


@landmark("olecranon", "b", "olecranon: the point of the elbow, back of the ulna's top",
          "vertex at the point of the section across the forearm bone (lowerarm01 -> "
          "lowerarm02 joints) through radiale farthest toward the outside of the elbow's bend "
          "(the shoulder -> elbow direction taken across the forearm)")
def _olecranon(g, L):
    return _section_extreme(g, g.v[L["radiale"]], _lower_arm_axis(g), _outside_of_elbow(g),
                            "olecranon")


@landmark("forearm_front", "b", "front (flexor side) of the forearm at its circumference level",
          "vertex at the point of the section across the forearm bone (lowerarm01 -> "
          "lowerarm02 joints) 30 % of the way from the elbow to the wrist joint (the forearm's "
          "greatest girth) farthest toward the inside of the elbow's bend")
def _forearm_front(g, L):
    elbow = g.joints["lowerarm01.L"]
    level = elbow + 0.3 * (g.joints["wrist.L"] - elbow)
    return _section_extreme(g, level, _lower_arm_axis(g), -_outside_of_elbow(g), "forearm_front")


@landmark("forearm_back", "b", "back (extensor side) of the forearm at its circumference level",
          "vertex at the point of the section across the forearm bone through "
          "forearm_front farthest toward the outside of the elbow's bend")
def _forearm_back(g, L):
    return _section_extreme(g, g.v[L["forearm_front"]], _lower_arm_axis(g), _outside_of_elbow(g),
                            "forearm_back")


def _thumb_side(g, axis: np.ndarray) -> np.ndarray:
    """(3,) the wrist -> finger1-1 (thumb) joint direction across the unit ``axis`` (3,)."""
    return _across(g.joints["finger1-1.L"] - g.joints["wrist.L"], axis)


@landmark("forearm_radial", "b", "thumb side of the forearm at its circumference level",
          "vertex at the point of the section across the forearm bone through forearm_front "
          "farthest toward the thumb (the wrist -> finger1-1 direction across the bone)")
def _forearm_radial(g, L):
    axis = _lower_arm_axis(g)
    return _section_extreme(g, g.v[L["forearm_front"]], axis, _thumb_side(g, axis),
                            "forearm_radial")


@landmark("forearm_ulnar", "b", "little-finger side of the forearm at its circumference level",
          "vertex at the point of the section across the forearm bone through forearm_front "
          "farthest from the thumb")
def _forearm_ulnar(g, L):
    axis = _lower_arm_axis(g)
    return _section_extreme(g, g.v[L["forearm_front"]], axis, -_thumb_side(g, axis),
                            "forearm_ulnar")


@landmark("ulnar_styloid", "b", "ulnar styloid: tip of the ulna's styloid process at the wrist",
          "vertex at the point of the section across the wrist bone (lowerarm02 -> "
          "wrist joints) through stylion farthest from the thumb (the wrist -> finger1-1 "
          "direction across the bone, reversed: the ulnar side)")
def _ulnar_styloid(g, L):
    axis = _bone_axis(g, "lowerarm02.L", "wrist.L")
    return _section_extreme(g, g.v[L["stylion"]], axis, -_thumb_side(g, axis), "ulnar_styloid")


@landmark("thigh_front", "b", "front of the thigh at the mid-thigh circumference level",
          "vertex at the most anterior point of the horizontal section of the thigh "
          "halfway between the upperleg01 (hip) and lowerleg01 (knee) joints")
def _thigh_front(g, L):
    mid = 0.5 * (g.joints["upperleg01.L"] + g.joints["lowerleg01.L"])
    return _section_extreme(g, mid, UP, FRONT, "thigh_front")


@landmark("thigh_back", "b", "back of the thigh at the mid-thigh circumference level",
          "vertex at the most posterior point of the horizontal section of the thigh "
          "through thigh_front")
def _thigh_back(g, L):
    return _section_extreme(g, g.v[L["thigh_front"]], UP, -FRONT, "thigh_back")


@landmark("thigh_lateral", "b", "outer side of the thigh at the mid-thigh circumference level",
          "vertex at the most lateral point of the horizontal section of the thigh through "
          "thigh_front")
def _thigh_lateral(g, L):
    return _section_extreme(g, g.v[L["thigh_front"]], UP, LATERAL, "thigh_lateral")


@landmark("thigh_medial", "b", "inner side of the thigh at the mid-thigh circumference level",
          "vertex at the most medial point of the horizontal section of the thigh through "
          "thigh_front")
def _thigh_medial(g, L):
    return _section_extreme(g, g.v[L["thigh_front"]], UP, -LATERAL, "thigh_medial")


@landmark("midpatella", "b", "midpatella: middle of the kneecap (knee height, midpatella)",
          "vertex at the most anterior point of the horizontal section of the leg "
          "through the lowerleg01 (knee) joint")
def _midpatella(g, L):
    return _section_extreme(g, g.joints["lowerleg01.L"], UP, FRONT, "midpatella")


@landmark("lateral_femoral_epicondyle", "b",
          "lateral femoral epicondyle: outer bony point of the knee, on the femur",
          "vertex at the most lateral point of the horizontal section of the leg "
          "through midpatella")
def _lateral_femoral_epicondyle(g, L):
    return _section_extreme(g, g.v[L["midpatella"]], UP, LATERAL, "lateral_femoral_epicondyle")


@landmark("calf_back", "b", "back of the calf at the calf circumference level (its greatest girth)",
          "most posterior lower-leg vertex (lowerleg joints' weight >= 0.5) between the "
          "lowerleg01 (knee) and foot (ankle) joints' heights")
def _calf_back(g, L):
    knee, ankle = g.joints["lowerleg01.L"][1], g.joints["foot.L"][1]
    shank = _side(g, r"lowerleg.*\.L") & (g.v[:, 1] < knee) & (g.v[:, 1] > ankle)
    return g.pick(shank, -g.v[:, 2], "calf_back")


@landmark("calf_front", "b", "front of the shin at the calf circumference level",
          "vertex at the most anterior point of the horizontal section of the leg "
          "through calf_back")
def _calf_front(g, L):
    return _section_extreme(g, g.v[L["calf_back"]], UP, FRONT, "calf_front")


@landmark("calf_lateral", "b", "outer side of the calf at the calf circumference level",
          "vertex at the most lateral point of the horizontal section of the leg through "
          "calf_back")
def _calf_lateral(g, L):
    return _section_extreme(g, g.v[L["calf_back"]], UP, LATERAL, "calf_lateral")


@landmark("calf_medial", "b", "inner side of the calf at the calf circumference level",
          "vertex at the most medial point of the horizontal section of the leg through "
          "calf_back")
def _calf_medial(g, L):
    return _section_extreme(g, g.v[L["calf_back"]], UP, -LATERAL, "calf_medial")


@landmark("lateral_malleolus", "b", "lateral malleolus: outer ankle bone, the fibula's lower end",
          "vertex at the most lateral point (+X taken across the bone) of the section "
          "across the ankle (lowerleg02 -> foot joints) through sphyrion")
def _lateral_malleolus(g, L):
    axis = _bone_axis(g, "lowerleg02.L", "foot.L")
    return _section_extreme(g, g.v[L["sphyrion"]], axis, _across(LATERAL, axis),
                            "lateral_malleolus")


def place(g: Geometry) -> dict[str, int]:
    """Run every rule in order; returns name -> body vertex (bilateral: both sides)."""
    left: dict[str, int] = {}
    for name, rule in RULES.items():
        left[name] = rule(g, left)
    out = {}
    for name, (side, _, _) in SPEC.items():
        if side == "m":
            if not g.midline[left[name]]:
                raise AssertionError(f"midline landmark {name} is off the midline")
            out[name] = left[name]
        else:
            if g.v[left[name], 0] <= 0:
                raise AssertionError(f"left landmark {name}_l is not on the left (+X)")
            out[f"{name}_l"] = left[name]
            out[f"{name}_r"] = int(g.mirror[left[name]])
    return out


def table_rows():
    """(name, side, description, rule) rows in table order, bilateral names expanded."""
    for name, (side, description, rule) in SPEC.items():
        if side == "m":
            yield name, "midline", description, rule
        else:
            for s, word in (("l", "left"), ("r", "right")):
                yield f"{name}_{s}", word, description, rule
