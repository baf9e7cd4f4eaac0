"""docs/conventions.md repeats the project contract (shared/CONVENTIONS.md) verbatim."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "CONVENTIONS.md"


@pytest.mark.skipif(not SHARED.is_file(), reason="the shared/ folder is not beside this checkout")
def test_conventions_copy_is_current():
    assert (ROOT / "docs" / "conventions.md").read_text() == SHARED.read_text()


def test_readme_names_the_two_commands():
    text = (ROOT / "README.md").read_text()
    assert "make demo" in text and "make test" in text
