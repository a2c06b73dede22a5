"""The README and the docs site say what the code does: every `python src/<script>.py` command they
show composes with Hydra (the `--cfg job` check: composition only, nothing runs), every claim of
identical results names the test that proves it, the test suite's time is stated once, and the
benchmark tables match their result files (benchmarks/tables.py --check). `mkdocs build --strict`
runs in CI (.ci/run), not here."""

from __future__ import annotations

import functools
import re
import shlex
import subprocess
import sys
from itertools import zip_longest

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.override_parser.overrides_parser import OverridesParser

from conftest import CONF, ROOT, compose_config

DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
FENCE = re.compile(r"^```[^\n]*\n(.*?)^```", re.DOTALL | re.MULTILINE)
SCRIPT = re.compile(r"\bpython3? src/(\w+)\.py\b")
# Which config each entry point composes (its @hydra.main); report.py takes a directory instead.
CONFIG_OF = {"train": "config", "search": "config", "evaluate": "evaluate", "plot": "plot", "package": "package"}
CITATION = re.compile(r"tests/(test_\w+)\.py::(test_\w+)")
CLAIM = re.compile(r"\b(bitwise|exact|exactly)\b", re.IGNORECASE)
SENTENCE_END = re.compile(r"(?<!e\.g\.)(?<!i\.e\.)(?<=[.!?])\s+(?=[A-Z`(*\[])")


def _rel(path) -> str:
    return str(path.relative_to(ROOT))


def _texts():
    return [(_rel(p), p.read_text()) for p in DOCS]


def _fenced_and_prose(text: str) -> tuple[list[str], str]:
    """The fenced code blocks (continuation lines joined) and the prose without them."""
    blocks = [block.replace("\\\n", " ") for block in FENCE.findall(text)]
    return blocks, FENCE.sub("\n", text)


def _shown_commands() -> list[tuple[str, str]]:
    """(page, command) for every `python src/<script>.py ...` in a code block line or inline code."""
    found = []
    for page, text in _texts():
        blocks, prose = _fenced_and_prose(text)
        candidates = [line for block in blocks for line in block.splitlines()]
        candidates += re.findall(r"`([^`]+)`", re.sub(r"\s*\n\s*", " ", prose))
        for candidate in candidates:
            for part in re.split(r"&&|;", candidate):
                match = SCRIPT.search(part)
                if match:
                    found.append((page, part[match.start():].strip()))
    return list(dict.fromkeys(found))


COMMANDS = _shown_commands()


def _is_placeholder(value: str) -> bool:
    return "<" in value or value in ("...", "???")


def _overrides(command: str) -> tuple[str, list[str]]:
    """(script, the command's overrides): comments, flags (-m, --cfg job) and redirections dropped,
    and overrides whose value is a placeholder (`run=<run>`, `resume=outputs/<date>/<time>`) skipped."""
    tokens = shlex.split(command, comments=True)
    script = SCRIPT.match(" ".join(tokens[:2]))[1]
    overrides, rest = [], iter(tokens[2:])
    for token in rest:
        if token[0] in ">|&" or token.startswith("2>"):
            break
        if token in ("--cfg", "-c", "--package", "-p"):
            next(rest, None)
        elif token.startswith("-"):
            continue
        elif script == "report":
            overrides.append(token)
        elif "=" not in token:
            raise AssertionError(f"{token!r} is not an override in: {command}")
        elif not _is_placeholder(token.split("=", 1)[1]):
            overrides.append(token)
    return script, overrides


def _combinations(overrides: list[str]) -> list[list[str]]:
    """A sweep's overrides as composable lists in which every swept value appears at least once (the
    value lists walked in step, a shorter one repeating its first value)."""
    choices = []
    for override in OverridesParser.create().parse_overrides(overrides):
        if override.is_sweep_override():
            head = override.input_line.split("=", 1)[0]
            choices.append([f"{head}={value}" for value in override.sweep_string_iterator()])
        else:
            choices.append([override.input_line])
    return [[v if v is not None else c[0] for v, c in zip(values, choices, strict=True)]
            for values in zip_longest(*choices)] or [[]]


@functools.cache
def _compose(config_name: str, overrides: tuple[str, ...]) -> None:
    """Composes once per distinct command line (several pages show the same ones)."""
    if config_name == "config":
        compose_config(list(overrides))
        return
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        compose(config_name, overrides=list(overrides))


def test_the_docs_show_commands_of_every_entry_point():
    scripts = {SCRIPT.search(command)[1] for _, command in COMMANDS}
    assert scripts >= {"train", "evaluate", "search", "plot", "report"}, scripts
    assert len(COMMANDS) > 40  # the parser found the pages' commands


@pytest.mark.parametrize("page,command", COMMANDS, ids=[f"{p}: {c[:80]}" for p, c in COMMANDS])
def test_every_shown_command_composes(page, command):
    script, overrides = _overrides(command)
    assert (ROOT / "src" / f"{script}.py").is_file(), f"{page}: src/{script}.py does not exist"
    if script == "report":  # a directory argument, not Hydra overrides
        assert len(overrides) <= 1, f"{page}: report.py takes one directory: {command}"
        return
    for combination in _combinations(overrides):
        try:
            _compose(CONFIG_OF[script], tuple(combination))
        except Exception as err:  # Hydra's own message says what does not compose
            pytest.fail(f"{page}: `{command}` does not compose ({combination}): {err}")


def test_every_benchmark_script_the_docs_name_exists():
    named = set()
    for _, text in _texts():
        named |= set(re.findall(r"\bbenchmarks/[\w-]+\.(?:py|sh)\b", text))
    missing = sorted(n for n in named if not (ROOT / n).is_file())
    assert named and not missing, missing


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


def test_every_claim_of_identical_results_names_a_test_that_exists():
    """A sentence saying "bitwise", "exact" or "exactly" about behaviour cites
    `tests/<file>.py::<test>`; a claim no test proves is worded without them."""
    unproven = []
    for page, text in _texts():
        for sentence in _sentences(text):
            if CLAIM.search(sentence) and not CITATION.search(sentence):
                unproven.append(f"{page}: {sentence[:160]}")
    assert not unproven, "claims without a test:\n" + "\n".join(unproven)


def test_every_cited_test_exists():
    missing = sorted({f"{page}: tests/{module}.py::{name}" for page, text in _texts()
                      for module, name in CITATION.findall(text) if not _test_exists(module, name)})
    assert not missing, "cited tests that do not exist:\n" + "\n".join(missing)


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


def test_the_suite_time_is_stated_once_on_the_tests_page():
    where = sorted({(page, n) for page, text in _texts() for n, paragraph in _paragraphs(text)
                    if any(p.search(paragraph) for p in SUITE_TIME)})
    assert len(where) == 1 and where[0][0] == "docs/tests.md", where
    quick_start = FENCE.search((ROOT / "README.md").read_text().split("## Quick start", 1)[1])[1]
    assert "docs/tests.md" in quick_start.splitlines()[-1]  # the pytest line points there


def test_the_readme_stays_short():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 300


def test_the_benchmark_tables_match_their_result_files():
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "tables.py"), "--check"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
