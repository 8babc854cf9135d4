"""The docs stand alone and say what the code does: no links or paths outside the repository, no
issue numbers, every relative link resolves, and the numbers docs/api.md prints are the ones
its example prints."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = sorted([ROOT / "README.md", *(ROOT / "docs").glob("*.md")])
LINK = re.compile(r"\]\(([^)\s]+)\)")


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_a_doc_points_only_inside_the_repository(doc):
    text = doc.read_text()
    assert "../shared" not in text and "shared/seed" not in text
    assert not re.search(r"https?://", text), "a link outside the repository"
    assert not re.search(r"\bissues?\s+#?\d+|(?<![\w`&])#\d+\b", text, re.I), "an issue number"
    for target in LINK.findall(text):
        path = target.split("#")[0]
        if path:
            assert (doc.parent / path).exists(), f"{doc.name}: link to missing {target}"


def test_every_doc_is_reachable_from_the_readme():
    linked = {(ROOT / t.split("#")[0]).resolve() for t in LINK.findall(
        (ROOT / "README.md").read_text()) if t.split("#")[0]}
    for doc in DOCS[1:]:
        assert doc.resolve() in linked, f"README.md does not link {doc.relative_to(ROOT)}"


def _example(doc: str, heading: str) -> str:
    """The first python block after ``heading`` in ``doc``."""
    text = (ROOT / "docs" / doc).read_text()
    after = text[text.index(heading):]
    return re.search(r"```python\n(.*?)```", after, re.S).group(1)


def test_api_light_types_example_prints_what_the_doc_says(tmp_path):
    code = _example("api.md", "## Light types, filters, cascades and frame reuse")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=600, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    printed = res.stdout.splitlines()
    # each print's comment states its output (its part before ":" or ";")
    claims = [(line.split("#", 1) + [""])[1].split(":")[0].split(";")[0].strip()
              for line in code.splitlines() if line.startswith("print(")]
    assert len(claims) == len(printed) == 7, (claims, printed)
    for claim, out in zip(claims, printed, strict=True):
        if claim == "six (512, 512) cube faces":
            assert out == str([(512, 512)] * 6)
        elif claim[:1].isdigit() or claim[:1] == "[":
            assert out.startswith(claim), (claim, out)
    draws = int(printed[0].split()[-1])
    prose = (ROOT / "docs" / "api.md").read_text()
    assert f"The {draws} draw calls of the first frame" in prose
