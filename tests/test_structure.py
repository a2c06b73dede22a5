"""The package's shape, read with `ast`: its import graph has no cycle (every `import` and `from ...
import` of an rlpipe module, at module level, under `TYPE_CHECKING` and inside functions alike), and
no module or function is longer than one reads top to bottom (400 and 60 lines; trainer.py 350)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from conftest import ROOT

PACKAGE = ROOT / "src" / "rlpipe"


def module_name(path: Path, package: Path) -> str:
    parts = path.relative_to(package.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph(package: Path = PACKAGE) -> dict[str, set[str]]:
    modules = {module_name(p, package): p for p in package.rglob("*.py")}
    graph = {}
    for name, path in modules.items():
        edges = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                edges |= {a.name for a in node.names if a.name in modules}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                for alias in node.names:  # `from rlpipe.algos import dqn`: the module dqn, where it is one
                    sub = f"{node.module}.{alias.name}"
                    edges.add(sub if sub in modules else node.module)
        graph[name] = {e for e in edges if e in modules and e != name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Each cycle once, found by a depth-first walk (Tarjan's strongly connected components)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_package_imports_no_module_that_imports_it_back():
    assert cycles(import_graph()) == []


def test_a_cycle_is_found_wherever_its_imports_are(tmp_path):
    package = tmp_path / "rlpipe"
    (package / "sub").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "a.py").write_text("from rlpipe import b\n")
    (package / "b.py").write_text("def f():\n    from rlpipe.sub.c import x\n")  # inside a function
    (package / "sub" / "__init__.py").write_text("")
    (package / "sub" / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import rlpipe.a\n")
    assert cycles(import_graph(package)) == [["rlpipe.a", "rlpipe.b", "rlpipe.sub.c"]]


def sizes(package: Path = PACKAGE) -> list[str]:
    """Modules over 400 lines, functions over 60 (`end_lineno - lineno + 1`), trainer.py over 350."""
    found = []
    for path in sorted(package.rglob("*.py")):
        text, name = path.read_text(), module_name(path, package)
        lines = len(text.splitlines())
        if lines > (350 if name == "rlpipe.trainer" else 400):
            found.append(f"{name}: {lines} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node.end_lineno - node.lineno + 1 > 60:
                found.append(f"{name}.{node.name}: {node.end_lineno - node.lineno + 1} lines")
    return found


def test_no_module_or_function_outgrows_what_reads_top_to_bottom():
    assert sizes() == []


def test_an_oversized_function_is_named(tmp_path):
    package = tmp_path / "rlpipe"
    package.mkdir()
    (package / "long.py").write_text("def f():\n" + "    x = 1\n" * 60)
    assert sizes(package) == ["rlpipe.long.f: 61 lines"]


GENERIC = ("rlpipe.trainer", "rlpipe.run", "rlpipe.selection", "rlpipe.evaluate_run", "rlpipe.run_outputs",
           "rlpipe.update", "rlpipe.config")
FAMILY_MODULES = {"rlpipe.atari", "rlpipe.envs.atari", "rlpipe.envs.mujoco", "rlpipe.envs.torch_native",
                  "rlpipe.envs.gymnasium", "rlpipe.torch_envs"}


def names_of_components(module: str) -> list[str]:
    """Env families and algorithms that a generic module names: imports of a family's module, the
    literal names of families and algorithms, and `env.atari`-style reads."""
    from rlpipe.algos import ALGORITHMS
    from rlpipe.envs import FAMILIES

    path = PACKAGE.parent.joinpath(*module.split(".")).with_suffix(".py")
    tree, graph = ast.parse(path.read_text()), import_graph()
    found = sorted(f"imports {m}" for m in graph[module] & FAMILY_MODULES)
    # "torch" and "gymnasium" are libraries' names too (versions, env.backend's values): not flagged
    names = ({f.name for f in FAMILIES} - {"torch", "gymnasium"}) | set(ALGORITHMS)
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and node.value in names:
            found.append(f"names {node.value!r} (line {node.lineno})")
        if isinstance(node, ast.Attribute) and node.attr in names and not isinstance(node.ctx, ast.Store):
            found.append(f"reads .{node.attr} (line {node.lineno})")
    return found


@pytest.mark.parametrize("module", GENERIC)
def test_the_generic_modules_name_no_env_family_or_algorithm(module):
    assert names_of_components(module) == []


@pytest.mark.parametrize("module, names", [
    ("rlpipe", ["train", "load_agent", "evaluate", "TrainResult", "TrainedAgent", "quiet_third_party"]),
    ("rlpipe.schema", ["Config", "TrainerConfig", "EnvConfig", "DQNConfig", "A2CConfig", "PPOConfig", "SACConfig",
                       "TD3Config", "QNetworkConfig", "ActorConfig", "setting", "Checked"]),
    ("rlpipe.algos", ["make_agent", "ALGORITHMS"]),
    ("rlpipe.algos.dqn", ["make_agent", "DQNConfig"]),
    ("rlpipe.algos.a2c", ["make_agent", "bootstrap_from_last_state"]),
    ("rlpipe.envs", ["make_env", "MountainCarShaping", "TruncationAsTermination", "observation_size"]),
    ("rlpipe.atari", ["env_id", "games", "human_normalised", "make_gym_env", "END_OF_LIFE"]),
])
def test_moved_names_keep_their_public_import_paths(module, names):
    import importlib

    imported = importlib.import_module(module)
    assert [n for n in names if not hasattr(imported, n)] == []
