"""Write the correlations of the ANSUR II body sets' rows, computed from the raw data.

For each of ``params/ansur2-body-female.csv`` and ``-male.csv``: the ANSUR II column each row
measures (named in its ``source`` cell, e.g. ``'Stature' (stature)``), the same group the set's
means come from (DODRace = 1, White; ages 18-25), and the Pearson correlation between every
two of those columns over that group. Written to ``params/correlations/<set>.csv``: comment
lines (source, group, n, the column of each row), then a square table, one row and one column
per parameter as the set names it (a bilateral ``{s}`` row stands for both sides, which are
sampled alike). ``core/sampling.py`` reads it; the set's means must match the raw data's.

Run: ``python tools/ansur2_correlations.py [--raw DIR]`` (default ``../shared/reference/
ansur2_raw`` beside the checkout: ``ANSUR II FEMALE Public.csv``, ``ANSUR II MALE Public.csv``).
"""
from __future__ import annotations

import argparse
import io
import re
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
RAW_FILES = {"female": "ANSUR II FEMALE Public.csv", "male": "ANSUR II MALE Public.csv"}
GROUP = "DODRace = 1 (White), Age 18-25"
COLUMN = re.compile(r"\(([a-z]+)\), White 18-25")


def group_of(raw: pd.DataFrame) -> pd.DataFrame:
    """The rows of ``raw`` (lower-case columns) in GROUP."""
    return raw[(raw["dodrace"] == 1) & raw["age"].between(18, 25)]


def read_raw(path: Path) -> pd.DataFrame:
    """An ANSUR II public CSV with lower-case column names (the female file capitalises
    some; both are Latin-1)."""
    raw = pd.read_csv(path, encoding="latin-1")
    raw.columns = [c.strip().lower() for c in raw.columns]
    return raw


def set_columns(set_path: Path) -> pd.DataFrame:
    """(parameter, column, mean) of each row of a parameter set, the ANSUR II column from its
    ``source`` cell."""
    rows = pd.read_csv(set_path, comment="#")
    found = rows["source"].str.extract(COLUMN)[0]
    if found.isna().any():
        raise SystemExit(f"{set_path}: no ANSUR II column in the source of "
                         f"{', '.join(rows['name'][found.isna()])}")
    return pd.DataFrame({"parameter": rows["name"], "column": found, "mean": rows["mean"]})


def correlation_table(set_name: str, columns: pd.DataFrame, group: pd.DataFrame,
                      raw_file: str) -> str:
    """The CSV text of ``params/correlations/<set_name>.csv``."""
    data = group[columns["column"].tolist()]
    means = data.mean().to_numpy()
    if not np.allclose(means, columns["mean"].to_numpy(), atol=0.006):
        raise SystemExit(f"{set_name}: the set's means differ from the raw data's group means")
    r = np.corrcoef(data.to_numpy(float), rowvar=False)
    names = columns["parameter"].tolist()
    out = io.StringIO()
    out.write(f"# correlations of: {set_name}\n"
              f"# source: ANSUR II public raw data, '{raw_file}' (US Army Natick 2012; released "
              "by the Open Design Lab, Penn State); public domain\n"
              "# citation: Gordon CC et al. 2012 Anthropometric Survey of U.S. Army Personnel: "
              "Methods and Summary Statistics. NATICK/TR-15/007, 2014\n"
              f"# group: {GROUP}, n = {len(data)} (complete rows)\n"
              "# method: Pearson correlation of the raw columns over the group "
              "(tools/ansur2_correlations.py)\n"
              "# columns: " + "; ".join(f"{p} = {c}" for p, c in
                                         zip(names, columns["column"])) + "\n")
    pd.DataFrame(r, index=pd.Index(names, name="parameter"), columns=names).to_csv(
        out, float_format="%.4f", lineterminator="\n")
    return out.getvalue()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--raw", type=Path,
                    default=ROOT.parent / "shared" / "reference" / "ansur2_raw")
    args = ap.parse_args()
    (ROOT / "params" / "correlations").mkdir(exist_ok=True)
    for sex, raw_file in RAW_FILES.items():
        set_name = f"ansur2-body-{sex}"
        group = group_of(read_raw(args.raw / raw_file))
        text = correlation_table(set_name, set_columns(ROOT / "params" / f"{set_name}.csv"),
                                 group, raw_file)
        target = ROOT / "params" / "correlations" / f"{set_name}.csv"
        target.write_text(text)
        print(f"wrote {target.relative_to(ROOT)} (n = {len(group)})")


if __name__ == "__main__":
    main()
