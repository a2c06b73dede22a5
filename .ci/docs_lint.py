"""The docs' prose checks, a CI step (.ci/run) before the tests: a sentence saying "bitwise", "exact"
or "exactly" cites the test that proves it (`tests/<file>.py::<test>`), every cited test exists,
the test suite's time is stated once (docs/tests.md), and the README stays short.

    python .ci/docs_lint.py      # one line per finding; exit 1 if any
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
FENCE = re.compile(r"^```[^\n]*\n(.*?)^```", re.DOTALL | re.MULTILINE)
CITATION = re.compile(r"tests/(test_\w+)\.py::(test_\w+)")
CLAIM = re.compile(r"\b(bitwise|exact|exactly)\b", re.IGNORECASE)
SENTENCE_END = re.compile(r"(?<!e\.g\.)(?<!i\.e\.)(?<=[.!?])\s+(?=[A-Z`(*\[])")
README_LINES = 300


def _texts():
    return [(str(p.relative_to(ROOT)), p.read_text()) for p in DOCS]


def _fenced_and_prose(text: str) -> tuple[list[str], str]:
    blocks = [block.replace("\\\n", " ") for block in FENCE.findall(text)]
    return blocks, FENCE.sub("\n", text)


def _sentences(text: str) -> list[str]:
    """Code-block lines, table rows, list items, headings and the sentences of each paragraph."""
    blocks, prose = _fenced_and_prose(text)
    out = [line for block in blocks for line in block.splitlines()]
    paragraph: list[str] = []

    def flush():
        if paragraph:
            out.extend(SENTENCE_END.split(" ".join(paragraph)))
            paragraph.clear()

    for line in prose.splitlines():
        stripped = line.strip()
        if not stripped or stripped.startswith(("|", "#", "<!--")):
            flush()
            if stripped:
                out.append(stripped)
        elif re.match(r"([-*]|\d+\.)\s", stripped):
            flush()
            paragraph.append(stripped)
        else:
            paragraph.append(stripped)
    flush()
    return out


def _test_exists(module: str, name: str) -> bool:
    path = ROOT / "tests" / f"{module}.py"
    return path.is_file() and re.search(rf"^\s*def {name}\(", path.read_text(), re.MULTILINE) is not None


def unproven_claims() -> list[str]:
    """A sentence saying "bitwise", "exact" or "exactly" about behaviour cites
    `tests/<file>.py::<test>`; a claim no test proves is worded without them."""
    unproven = []
    for page, text in _texts():
        for sentence in _sentences(text):
            if CLAIM.search(sentence) and not CITATION.search(sentence):
                unproven.append(f"{page}: {sentence[:160]}")
    return [f"claim without a test: {u}" for u in unproven]


def missing_tests() -> list[str]:
    missing = sorted({f"{page}: tests/{module}.py::{name}" for page, text in _texts()
                      for module, name in CITATION.findall(text) if not _test_exists(module, name)})
    return [f"cited test does not exist: {m}" for m in missing]


# A duration next to a test count ("1170.3 s for 275 tests"), or pytest / the suite with a duration.
SUITE_TIME = [
    re.compile(r"\b\d[\d.,]*\s*(?:s|min|minutes|h|hours)\b.{0,40}?\b\d+ tests\b"),
    re.compile(r"\b\d+ tests\b.{0,40}?\b\d[\d.,]*\s*(?:s|min|minutes|h|hours)\b"),
    re.compile(r"\b(?:pytest|suite)\b.{0,80}?\b(?:about|takes|took|in)\s+\d[\d.,-]*\s*(?:s|min|minutes)\b",
               re.IGNORECASE),
]


def _paragraphs(text: str) -> list[tuple[int, str]]:
    """(first line number, the paragraph's lines joined): a statement may wrap."""
    out, start, lines = [], 1, []
    for n, line in enumerate([*text.splitlines(), ""], 1):
        if line.strip():
            start = n if not lines else start
            lines.append(line.strip())
        elif lines:
            out.append((start, " ".join(lines)))
            lines = []
    return out


def suite_time_statements() -> list[str]:
    where = sorted({(page, n) for page, text in _texts() for n, paragraph in _paragraphs(text)
                    if any(p.search(paragraph) for p in SUITE_TIME)})
    found = [] if len(where) == 1 and where[0][0] == "docs/tests.md" else [
        f"the suite's time must be stated once, on docs/tests.md; found at {where}"]
    quick_start = FENCE.search((ROOT / "README.md").read_text().split("## Quick start", 1)[1])[1]
    if "docs/tests.md" not in quick_start.splitlines()[-1]:  # the pytest line points there
        found.append("README's quick start: its last line (pytest) must point to docs/tests.md")
    return found


def long_readme() -> list[str]:
    lines = len((ROOT / "README.md").read_text().splitlines())
    return [f"README.md has {lines} lines (at most {README_LINES})"] if lines > README_LINES else []


def main() -> int:
    findings = [*unproven_claims(), *missing_tests(), *suite_time_statements(), *long_readme()]
    for finding in findings:
        print(finding)
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main())
