"""README and docs/*.md link only inside the repository, and every link resolves."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)|<(https?://[^>]+)>|^\[[^\]]+\]:\s*(\S+)",
                  re.MULTILINE)


def _targets(text: str) -> list[str]:
    return [next(g for g in m.groups() if g) for m in LINK.finditer(text)]


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_links_stay_in_the_repository(doc):
    text = doc.read_text(encoding="utf-8")
    assert "shared/" not in text and "../shared" not in text
    for target in _targets(text):
        assert not re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I), f"{doc.name}: {target}"
        path = target.split("#", 1)[0]
        if not path:
            continue  # an anchor on the same page
        assert not path.startswith("/"), f"{doc.name}: {target}"
        resolved = (doc.parent / path).resolve()
        assert resolved.is_relative_to(ROOT), f"{doc.name}: {target} leaves the repository"
        assert resolved.exists(), f"{doc.name}: {target} does not exist"


def test_the_link_finder_finds_links():
    text = "see [a](../x.md), [b](https://e.org) and <http://f.org>\n[c]: ../../y\n"
    assert _targets(text) == ["../x.md", "https://e.org", "http://f.org", "../../y"]


def test_readme_points_at_the_model_page():
    assert "docs/model.md" in _targets((ROOT / "README.md").read_text(encoding="utf-8"))
    model = (ROOT / "docs" / "model.md").read_text(encoding="utf-8")
    for eq in ("(1)", "(3)", "(4)", "(5)", "(8)", "(13)", "(22)", "(26)", "(27)", "(28)",
               "(29)", "(30)"):
        assert eq in model, eq
    assert "Nonlinear Dynamics" in model
