"""Feature groups of report rows: which part of the figure a parameter describes (eyes, nose,
lips, face, body), from the words of its name. The report panel and the z-score profile
chart group their rows by it."""
from __future__ import annotations

from functools import lru_cache

# feature -> words of a parameter's name, tried in this order (the first match wins);
# a name matching none is "body"
FEATURE_WORDS = (
    ("face", ("ear_",)),
    ("eyes", ("eye", "canth", "palpebr")),
    ("lips", ("lip", "vermilion", "philtr", "labial", "mouth", "stomion")),
    ("nose", ("nose", "nasal")),
    ("body", ("stature", "tall", "nipple", "trochant", "crotch", "hand", "acromi", "radiale",
              "stylion", "cervicale", "suprasternale", "chest", "waist", "iliocrist",
              "tibiale")),
    ("face", ("face", "facial", "head", "brow", "third", "ear", "mandib", "zygo", "frontal",
              "menton", "tragion", "chin")),
)
FEATURES = ("eyes", "nose", "lips", "face", "body")


@lru_cache(maxsize=4096)
def feature_of(parameter: str) -> str:
    """The feature group ("eyes", "nose", "lips", "face" or "body") of a parameter name."""
    name = str(parameter).lower()
    for feature, words in FEATURE_WORDS:
        if any(w in name for w in words):
            return feature
    return "body"

