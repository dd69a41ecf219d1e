"""The package's import contract: which parts may know about which.

Imports are read from the source with `ast`, so the test sees what each module asks for, not
what happens to be loaded. The whole tree is read: an import inside a function counts, since it
runs when the function does. Imports under `if TYPE_CHECKING:` are annotations only: the
runtime checks leave them out, the layer and cycle checks at the end count them. The
top-level `hindsight` package is the API facade and is left out of the graph.
"""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "hindsight"


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in sorted(ROOT.rglob("*.py"))}
LEARNERS = tuple(m for m in MODULES if m.startswith("hindsight.algos"))
"""Every module of `hindsight.algos`: the learners and the networks and encoders they are built
from, read from the directory so that a new learner is covered without editing this list."""


def _runtime_nodes(tree: ast.AST) -> list[ast.AST]:
    """Every node except those under `if TYPE_CHECKING:`."""
    nodes: list[ast.AST] = []
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            stack.extend(node.orelse)
            continue
        nodes.append(node)
        stack.extend(ast.iter_child_nodes(node))
    return nodes


@cache
def imports_of(
    name: str, top_level_only: bool = False, annotations: bool = False
) -> frozenset[str]:
    """Absolute names a module imports (`from a import b` yields a and, if a module, a.b);
    with `annotations`, those under `if TYPE_CHECKING:` too."""
    tree = ast.parse(MODULES[name].read_text())
    nodes: list[ast.AST]
    if annotations:
        nodes = list(ast.walk(tree))
    else:
        nodes = list(tree.body) if top_level_only else _runtime_nodes(tree)
    found: set[str] = set()
    for node in nodes:
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
            found.update(f"{node.module}.{a.name}" for a in node.names)
    return frozenset(found)


def internal_edges(name: str, top_level_only: bool, annotations: bool = False) -> set[str]:
    """Package modules that importing `name` runs: each imported module and the packages above
    it, except the packages `name` itself lives in (a package importing its own modules is
    not a cycle) and the top-level facade."""
    edges = set()
    for imported in imports_of(name, top_level_only, annotations):
        if imported not in MODULES:
            continue
        parts = imported.split(".")
        for depth in range(2, len(parts) + 1):
            target = ".".join(parts[:depth])
            if target in MODULES and not name.startswith(target + ".") and target != name:
                edges.add(target)
    return edges


def closure(name: str) -> set[str]:
    seen: set[str] = set()
    todo = [name]
    while todo:
        for nxt in internal_edges(todo.pop(), top_level_only=False) - seen:
            seen.add(nxt)
            todo.append(nxt)
    return seen


def external_imports(names: set[str]) -> set[str]:
    return {i.split(".")[0] for n in names for i in imports_of(n) if not i.startswith("hindsight")}


def test_the_graph_covers_the_whole_package():
    assert {"hindsight.types", "hindsight.training.train", "hindsight.replay.sampler"} <= set(
        MODULES
    )


def test_the_shared_types_import_nothing_else_from_the_package():
    assert internal_edges("hindsight.types", top_level_only=False) == set()


def test_the_learner_kinds_import_only_the_ground_and_no_torch():
    """`algos.kinds` is the contract the trainer and the builders name; the networks come
    with the package it lives in, not with it."""
    assert internal_edges("hindsight.algos.kinds", top_level_only=False) == {
        "hindsight.types",
        "hindsight.config",
        "hindsight.config.learners",
    }
    assert "torch" not in external_imports({"hindsight.algos.kinds"})


@pytest.mark.parametrize("learner", LEARNERS)
def test_learners_import_neither_replay_nor_distributed(learner):
    reached = closure(learner)
    assert not {m for m in reached if m.startswith("hindsight.replay")}, reached
    assert "hindsight.distributed" not in reached


def test_replay_imports_no_torch_even_indirectly():
    replay = {m for m in MODULES if m.startswith("hindsight.replay")}
    reached = replay | set().union(*(closure(m) for m in replay))
    assert "torch" not in external_imports(reached), sorted(reached)


def test_rollout_imports_no_learner():
    assert not {m for m in closure("hindsight.training.rollout") if m.startswith("hindsight.algos")}


def test_policy_imports_no_trainer():
    reached = closure("hindsight.policy")
    assert "hindsight.training.train" not in reached and "hindsight.training.parts" not in reached


def test_only_distributed_imports_torch_distributed():
    users = {n for n in MODULES if any(i.startswith("torch.distributed") for i in imports_of(n))}
    assert users == {"hindsight.distributed"}


def import_cycles(top_level_only: bool, annotations: bool = False) -> list[set[str]]:
    """The groups of package modules that reach each other through imports (the strongly
    connected components of the import graph with more than one member), by Tarjan's method."""
    graph = {n: internal_edges(n, top_level_only, annotations) - {"hindsight"} for n in MODULES}
    del graph["hindsight"]
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[set[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        for nxt in sorted(graph[node]):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            group = set(stack[stack.index(node) :])
            del stack[stack.index(node) :]
            if len(group) > 1:
                cycles.append(group)

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return cycles


def test_learners_cover_every_module_of_algos():
    names = {m.rpartition(".")[2] for m in LEARNERS}
    assert {"ddpg", "dqn", "td3", "sac", "gcsl", "ppo", "coop", "recurrent", "stack"} <= names
    assert {"kinds", "learner", "common", "factory"} <= names  # the contract and the builders
    assert "noisy" in names and "hindsight.algos" in LEARNERS  # the package's own __init__ too


def test_function_level_imports_are_read():
    assert "hindsight.training.runs" in imports_of("hindsight.cli")  # inside cli._train
    assert "hindsight.training.runs" not in imports_of("hindsight.cli", top_level_only=True)


def test_there_are_no_module_level_import_cycles():
    assert import_cycles(top_level_only=True) == []


def test_there_are_no_import_cycles_counting_imports_inside_functions():
    assert import_cycles(top_level_only=False) == []


def test_config_error_is_still_importable_from_config():
    from hindsight import config
    from hindsight.config import checks as config_checks

    assert config.ConfigError is config_checks.ConfigError


def test_the_off_policy_schedule_does_not_know_the_on_policy_one():
    """`runs.make_trainer` picks between them; `onpolicy` builds on `train`, not back."""
    assert "hindsight.training.onpolicy" not in closure("hindsight.training.train")
    assert {"hindsight.training.train", "hindsight.training.onpolicy"} <= internal_edges(
        "hindsight.training.runs", False
    )


LAYERS = {
    **dict.fromkeys(("types", "config", "goal_functions", "seeding", "device"), 0),
    **dict.fromkeys(("replay", "envs", "algos"), 1),
    "runio": 2,
    "training": 3,
    **dict.fromkeys(("cli", "policy", "distributed", "buffer", "tune", "__main__"), 4),
}
"""Each package of the tree (a folder or a module beside them) and its layer: the ground (the
values that travel, the run config, the env's goal functions), replay, envs and algos beside
each other, the run's input and output, the schedules, the face. A package imports only from
the layers below it; within the ground and within the face, freely."""


def package_of(module: str) -> str:
    return module.split(".")[1] if "." in module else module


def back_edges() -> dict[tuple[str, str], set[str]]:
    """(importer, imported) packages against the layers, with the imports behind each,
    counting imports inside functions and under `if TYPE_CHECKING:`."""
    found: dict[tuple[str, str], set[str]] = {}
    for name in MODULES:
        if name == "hindsight":  # the facade, above everything
            continue
        for target in internal_edges(name, top_level_only=False, annotations=True):
            low, high = package_of(name), package_of(target)
            if low == high or target == "hindsight":
                continue
            below = LAYERS[high] < LAYERS[low]
            if not below and not (LAYERS[high] == LAYERS[low] in (0, 4)):
                found.setdefault((low, high), set()).add(f"{name} -> {target}")
    return found


def test_every_package_has_a_layer():
    assert {package_of(m) for m in MODULES} - {"hindsight"} == set(LAYERS)


def test_packages_import_only_from_the_layers_below_them():
    assert back_edges() == {}


def test_the_config_imports_no_learner_and_training_no_face():
    edges = back_edges()
    assert ("config", "algos") not in edges and ("training", "distributed") not in edges
    assert ("algos", "training") not in edges and ("runio", "policy") not in edges


def test_there_are_no_import_cycles_counting_type_checking_imports():
    assert import_cycles(top_level_only=False, annotations=True) == []
