"""The layer check (`make lint`): softfix_cli's folders are the pipeline's stages, and each imports
only from itself and the folders below it.

    base < scene < physics < planning < runs < stages < perturb < report < cli

`python tests/layers.py` parses every module of softfix_cli with `ast` and fails, naming the
importing module, the imported one and both layers, when

1. a module belongs to no layer (`LAYERS`: by dotted prefix, the longest wins);
2. a module imports from a layer above its own — at the top of the module, inside a function or
   under `TYPE_CHECKING` alike, and a `"module:attribute"` string (how the planner registry names
   its implementations, imported on first use) counts as an import too;
3. imports run in a circle sideways: at every level of the folder tree, the modules and
   sub-packages side by side may not import each other in a circle (scene/config.py and
   scene/assets/ may not both import the other, nor may two modules), and no module imports the
   `__init__` of a package it is in (that runs in a circle through the package);
4. a folder of modules has no __init__.py (setuptools would leave it out of the package).
"""

from __future__ import annotations

import ast
import re
import sys
from dataclasses import dataclass
from pathlib import Path

TOP = "softfix_cli"
#: The layers, lowest first: a layer's modules by dotted prefix (the top package itself, its
#: public API, only by its exact name).
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("base", ("softfix_cli.errors", "softfix_cli.files", "softfix_cli.version")),
    ("scene", ("softfix_cli.scene",)),
    ("physics", ("softfix_cli.physics",)),
    ("planning", ("softfix_cli.planning",)),
    ("bounds", ("softfix_cli.bounds",)),
    ("runs", ("softfix_cli.runs",)),
    ("stages", ("softfix_cli.stages",)),
    ("perturb", ("softfix_cli.perturb",)),
    ("report", ("softfix_cli.report",)),
    ("cli", ("softfix_cli.cli", TOP)),
)
ORDER = " < ".join(name for name, _ in LAYERS)
IMPLEMENTATION = re.compile(r"(softfix_cli(?:\.\w+)+):\w+")


@dataclass(frozen=True)
class Import:
    """One import of a softfix_cli module: who imports what, where, and how (top, function,
    TYPE_CHECKING or string)."""

    importer: str
    imported: str
    path: Path
    line: int
    how: str

    @property
    def where(self) -> str:
        return f"{self.path}:{self.line}"


def module_names(package: Path) -> dict[str, Path]:
    """Every module under `package` (the softfix_cli folder) by dotted name; a package by its own
    name (its __init__.py)."""
    names = {}
    for path in sorted(package.rglob("*.py")):
        parts = list(path.relative_to(package.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        names[".".join(parts)] = path
    return names


def _how(parents: list[ast.AST]) -> str:
    for node in parents:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            return "inside a function"
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            return "under TYPE_CHECKING"
    return "at the top"


def imports_of(name: str, path: Path, modules: dict[str, Path]) -> list[Import]:
    """The softfix_cli modules `name` (at `path`) imports, wherever in the module the import is."""
    tree = ast.parse(path.read_text(), str(path))
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found: list[Import] = []

    def add(target: str, node: ast.AST, how: str) -> None:
        found.append(Import(name, target, path, getattr(node, "lineno", 0), how))

    def visit(node: ast.AST, parents: list[ast.AST]) -> None:
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == TOP or alias.name.startswith(TOP + "."):
                    add(alias.name, node, _how(parents))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if module == TOP or module.startswith(TOP + "."):
                for alias in node.names:
                    sub = f"{module}.{alias.name}"
                    add(sub if sub in modules else module, node, _how(parents))
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            match = IMPLEMENTATION.fullmatch(node.value)
            if match:
                add(match.group(1), node, "as a module:attribute string")
        for child in ast.iter_child_nodes(node):
            visit(child, [node, *parents])

    visit(tree, [])
    return found


def layer_of(module: str) -> int | None:
    """The index in `LAYERS` of the layer `module` is in (None: none)."""
    best: tuple[int, int] | None = None
    for index, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if module == prefix or (prefix != TOP and module.startswith(prefix + ".")):
                if best is None or len(prefix) > best[1]:
                    best = (index, len(prefix))
    return None if best is None else best[0]


def _circles(edges: dict[str, dict[str, Import]]) -> list[list[str]]:
    """One circle through each strongly connected group of more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    groups: list[list[str]] = []

    def connect(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        for other in sorted(edges.get(node, {})):
            if other not in index:
                connect(other)
                low[node] = min(low[node], low[other])
            elif other in stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            group = []
            while True:
                member = stack.pop()
                group.append(member)
                if member == node:
                    break
            if len(group) > 1:
                groups.append(sorted(group))

    for node in sorted(edges):
        if node not in index:
            connect(node)
    circles = []
    for group in groups:
        members = set(group)
        path = [group[0]]
        while True:  # walk inside the group until a node comes round again
            step = min(n for n in edges[path[-1]] if n in members)
            if step in path:
                circles.append(path[path.index(step) :] + [step])
                break
            path.append(step)
    return circles


def check(package: Path) -> list[str]:
    """What is wrong with the layering of the package at `package` (the softfix_cli folder), one
    line each (see the module docstring); empty when nothing is."""
    modules = module_names(package)
    problems = []
    for folder in sorted({path.parent for path in modules.values()}):
        if not (folder / "__init__.py").is_file():
            problems.append(f"{folder}: a folder of modules without __init__.py (not installed as a package)")
    for name in modules:
        if layer_of(name) is None:
            problems.append(f"{modules[name]}: {name} is in no layer; add its folder to LAYERS in {__file__}")
    sideways: dict[str, dict[str, dict[str, Import]]] = {}  # parent → its children's edges
    for name, path in modules.items():
        for imp in imports_of(name, path, modules):
            a, b = imp.importer, imp.imported
            if a == b:
                continue
            low, high = layer_of(a), layer_of(b)
            if low is not None and high is not None and high > low:
                problems.append(
                    f"{imp.where}: {a} (layer {LAYERS[low][0]}) imports {b} (layer {LAYERS[high][0]}) "
                    f"{imp.how}: a layer imports only from itself and the layers below it ({ORDER})"
                )
            if a.startswith(b + "."):
                problems.append(f"{imp.where}: {a} imports {b} {imp.how}: the __init__ of a package it is "
                                "in (a circle through the package)")  # fmt: skip
                continue
            if b.startswith(a + "."):
                continue  # (a package's __init__ importing its own modules)
            a_parts, b_parts = a.split("."), b.split(".")
            common = 0
            while a_parts[common] == b_parts[common]:
                common += 1
            parent = ".".join(a_parts[:common])
            left, right = ".".join(a_parts[: common + 1]), ".".join(b_parts[: common + 1])
            sideways.setdefault(parent, {}).setdefault(left, {}).setdefault(right, imp)
    for parent in sorted(sideways):
        edges = sideways[parent]
        for circle in _circles(edges):
            steps = "; ".join(
                f"{x} imports {y} ({edges[x][y].imported} at {edges[x][y].where}, {edges[x][y].how})"
                for x, y in zip(circle, circle[1:])
            )
            problems.append(f"imports in a circle in {parent}: {' -> '.join(circle)}: {steps}")
    return problems


def main(argv: list[str]) -> int:
    package = Path(argv[0]) if argv else Path(__file__).resolve().parent.parent / TOP
    problems = check(package)
    for problem in problems:
        print(f"layers: {problem}", file=sys.stderr)
    if problems:
        print(f"layers: {len(problems)} problem(s); the layers are {ORDER}", file=sys.stderr)
        return 1
    print(f"layers: ok ({len(module_names(package))} modules; {ORDER})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
