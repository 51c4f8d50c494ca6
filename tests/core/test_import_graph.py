"""The add-on's modules import one another without cycles. Read from the source with ast (no bpy, nothing
imported), so a cycle shows here even where Python would get away with it (an import inside a function, or one
at the end of a module after the names the other side needs): such cycles make a module's meaning depend on
import order, and the next edit turns them into an ImportError inside Blender."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = "addon"


def module_files(root=ROOT / PACKAGE):
    """{dotted module name: path} of every .py file of the package (a package's __init__ under its own name)."""
    modules = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        modules[".".join(parts)] = path
    return modules


def imported_modules(name, path, modules):
    """The package's modules that `name` (at `path`) imports, with every import statement it holds counted:
    those inside functions as well (they run on the first call, and close a cycle all the same).
    `from X import y` counts X.y when that is a module, else X; a package's __init__ is X itself. Parent
    packages that Python initialises on the way are not counted: a submodule may import its parent's siblings
    while the parent is still importing (that is no cycle between the two files)."""
    is_package = path.name == "__init__.py"
    here = name.split(".") if is_package else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name in modules:
                    found.add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base_parts = here[:len(here) - (node.level - 1)]
                base = ".".join(base_parts + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            for alias in node.names:
                child = f"{base}.{alias.name}"
                if child in modules:
                    found.add(child)
                elif base in modules:
                    found.add(base)
    found.discard(name)
    return found


def import_graph():
    modules = module_files()
    return {name: imported_modules(name, path, modules) for name, path in modules.items()}


def find_cycles(graph):
    """Every elementary cycle's first appearance on a depth-first walk (each as a list that starts and ends at
    the same module), enough to name what to break."""
    cycles, state, stack = [], {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                cycles.append(stack[stack.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node)
    return cycles


def test_the_graph_sees_the_imports_it_must():
    """The parser finds known edges of each kind (else an empty graph would pass the cycle test): a module
    import of a sibling (`from . import export`), a relative import of a name from a parent's sibling
    (`from ..core import svm`, a module), a name from a package __init__ (`from .core import get_device`)."""
    graph = import_graph()
    assert "addon.export" in graph["addon.engine"]
    assert "addon.core.svm" in graph["addon.export.shader_graph"]
    assert "addon.core" in graph["addon.viewport"]
    assert "addon.core.integrator" in graph["addon.core.session"]
    assert len(graph) > 40  # every module of the package, not a few


def test_find_cycles_finds_a_cycle_through_three_modules():
    assert find_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c", "a"]]
    assert find_cycles({"a": {"b"}, "b": set(), "c": {"a", "b"}}) == []


def test_no_import_cycles():
    cycles = find_cycles(import_graph())
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)
