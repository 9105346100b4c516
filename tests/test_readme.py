"""The README's code says what works: its ```python blocks run as written (each in a fresh
interpreter, in an empty folder), its quick start is the two commands it promises, and it
tells root users how to launch Jupyter."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
README = (REPO / "README.md").read_text(encoding="utf-8")


def blocks(lang: str) -> list[str]:
    """The fenced code blocks of the README in ``lang``, in order."""
    return re.findall(rf"^```{lang}\n(.*?)^```", README, flags=re.S | re.M)


def test_the_readme_has_a_python_block():
    assert blocks("python"), "README.md has no ```python block"


@pytest.mark.parametrize("i", range(len(blocks("python"))))
def test_python_block_runs_as_written(i, tmp_path):
    code = blocks("python")[i]
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, cwd=tmp_path)
    assert out.returncode == 0, f"README python block {i + 1} failed:\n{code}\n{out.stderr}"


def test_quick_start_is_install_then_launch_and_root_is_covered():
    first = blocks("bash")[0].strip().splitlines()
    assert first == ['python -m pip install -e ".[notebook]" && jupyter lab '
                     'notebooks/quickstart.ipynb'], first
    assert "jupyter lab --allow-root notebooks/quickstart.ipynb" in README
    ignored = (REPO / ".gitignore").read_text().splitlines()
    assert "notebooks/exports/" in ignored and "notebooks/exports/" in README


def test_pictures_the_readme_links_exist():
    for path in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", README):
        assert (REPO / path).is_file(), f"README links {path}, which is missing"
