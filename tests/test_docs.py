"""The README and the docs site say what the code does: every `python src/<script>.py` command they
show composes with Hydra (the `--cfg job` check: composition only, nothing runs), every benchmark
script they name exists, and the benchmark tables match their result files (benchmarks/tables.py
--check). The prose checks (claims cite tests, the suite time stated once, the README's length) are
.ci/docs_lint.py's, and `mkdocs build --strict`, both run by .ci/run."""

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
CONFIG_OF = {"train": "config", "search": "config", "evaluate": "evaluate", "plot": "plot", "package": "package",
             "export": "export"}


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


def test_the_benchmark_tables_match_their_result_files():
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "tables.py"), "--check"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
