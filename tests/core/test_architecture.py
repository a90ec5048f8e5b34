"""The architecture holds: no import cycle among the project's modules, no import of a
private name across packages, no package face rebinding one of its submodules' names.

Every ``.py`` file of the repository (core, operators, ui, the root package, tests, bench,
tools) is parsed with ``ast``; every import counts, at module level or inside a function
(a lazy import is still a dependency, it only hides the cycle until the call). An import
``from P import m`` of a submodule m of package P is an edge to ``P.m`` (the package's
``__init__`` is imported implicitly and is not counted); ``from M import name`` of a
non-module name is an edge to M. ``importlib.import_module("...")`` with a constant
absolute name counts as well; the root package's registry (``operators.ACTION_MODULES``,
imported by a computed name) is the one dynamic import, and goes one way.

Packages: each subpackage or single module of ``core`` (``core.spline``, ``core.algebra``,
``core.solve``, ``core.analysis``, ``core.offset``, ``core.planar``, ...), and each other top
folder (``operators``, ``ui``, ``tests``, ``bench``, ``tools``). A private name is one that
starts with ``_`` (dunders aside); importing one, or reading one as an attribute of an
imported module, is allowed only inside its own package.
"""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SKIP_DIRS = {".git", ".venv", ".venv-np2", "__pycache__", ".hypothesis", "dist", "out", "build"}
PATH_FOLDERS = ("tools",)  # folders put on sys.path by scripts and conftest files
EXTENSION_NAME = "freeform"  # Blender tests import the repository as this package

# The one allowed cycle: operator sugar on Spline (``s.derivative()``, ``s + t``, ...)
# imports core.algebra inside the methods (core/spline/spline.py), while the algebra is
# built on Spline. Nothing else may close a cycle.
ALLOWED_CYCLE_EDGES = {("core.spline.spline", "core.algebra")}


def _module_files():
    files = {}
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT)
        if set(rel.parts[:-1]) & SKIP_DIRS or rel.parts[0] in SKIP_DIRS:
            continue
        parts = list(rel.with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        files[".".join(parts)] = path
    return files


FILES = _module_files()
MODULES = set(FILES)


def _is_package(name):
    return FILES[name].name == "__init__.py"


def package_of(module):
    """The architectural package a module belongs to (see the module docstring)."""
    parts = module.split(".")
    if parts[0] == "core" and len(parts) >= 2:
        return ".".join(parts[:2])
    return parts[0]


def _resolve_absolute(name, importer):
    """Project module for an absolute import name, or None (a third-party module)."""
    if name == EXTENSION_NAME:
        return ""
    if name.startswith(EXTENSION_NAME + "."):
        name = name[len(EXTENSION_NAME) + 1:]
    if name in MODULES and name.split(".")[0] != "":
        top = name.split(".")[0]
        if top in MODULES or (ROOT / top).is_dir():
            return name
    # scripts and tests import siblings and PATH_FOLDERS modules by bare name
    folder = FILES[importer].parent.relative_to(ROOT).parts
    for base in [folder] + [(f,) for f in PATH_FOLDERS]:
        candidate = ".".join(base + tuple(name.split(".")))
        if candidate in MODULES:
            return candidate
    return None


def _package_name(importer):
    """The package a relative import of ``importer`` starts from."""
    return importer if _is_package(importer) else importer.rpartition(".")[0]


def _resolve_relative(level, module, importer):
    base = _package_name(importer).split(".") if _package_name(importer) else []
    if level - 1 > len(base):
        raise AssertionError(f"{importer}: relative import beyond the repository")
    base = base[:len(base) - (level - 1)]
    if module:
        base += module.split(".")
    return ".".join(base)


class _Imports(ast.NodeVisitor):
    """Edges (target, line, lazy) of one module, the private names it imports from other
    modules and the private attributes it reads from imported module aliases."""

    def __init__(self, name):
        self.name = name
        self.edges = []
        self.private = []  # (target module, private name, line)
        self.aliases = {}  # local name -> project module it is bound to
        self.depth = 0

    def _edge(self, target, node):
        if target is not None and target != self.name:
            self.edges.append((target, node.lineno, self.depth > 0))

    def visit_FunctionDef(self, node):
        # a pytest fixture returning importlib.import_module("...") is a module alias
        # wherever a test takes it as a parameter of the same name
        for stmt in ast.walk(node):
            if isinstance(stmt, ast.Return):
                target = self._import_module_target(stmt.value, self.name)
                if target is not None:
                    self.aliases[node.name] = target
        self.depth += 1
        self.generic_visit(node)
        self.depth -= 1

    visit_AsyncFunctionDef = visit_FunctionDef

    def visit_Import(self, node):
        for alias in node.names:
            target = _resolve_absolute(alias.name, self.name)
            self._edge(target, node)
            if target is not None:
                local = alias.asname or alias.name.split(".")[0]
                self.aliases[local] = target if alias.asname else \
                    _resolve_absolute(alias.name.split(".")[0], self.name)

    def visit_ImportFrom(self, node):
        if node.level:
            source = _resolve_relative(node.level, node.module, self.name)
        else:
            source = _resolve_absolute(node.module, self.name)
        if source is None:
            return
        for alias in node.names:
            sub = f"{source}.{alias.name}" if source else alias.name
            if sub in MODULES:
                self._edge(sub, node)
                self.aliases[alias.asname or alias.name] = sub
            else:
                self._edge(source, node)
                if _private(alias.name):
                    self.private.append((source, alias.name, node.lineno))

    @staticmethod
    def _import_module_target(node, importer):
        """Project module of ``importlib.import_module("constant")``, else None."""
        if not isinstance(node, ast.Call):
            return None
        func = node.func
        name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
        if (name == "import_module" and node.args and isinstance(node.args[0], ast.Constant)
                and isinstance(node.args[0].value, str) and not node.args[0].value.startswith(".")):
            return _resolve_absolute(node.args[0].value, importer)
        return None

    def visit_Call(self, node):
        self._edge(self._import_module_target(node, self.name), node)
        self.generic_visit(node)

    def visit_Assign(self, node):
        target = self._import_module_target(node.value, self.name)
        if target is not None:
            for t in node.targets:
                if isinstance(t, ast.Name):
                    self.aliases[t.id] = target
        self.generic_visit(node)

    def visit_Attribute(self, node):
        if isinstance(node.value, ast.Name) and _private(node.attr):
            target = self.aliases.get(node.value.id)
            if target is not None:
                self.private.append((target, node.attr, node.lineno))
        self.generic_visit(node)


def _private(name):
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _scan():
    out = {}
    for name, path in FILES.items():
        visitor = _Imports(name)
        visitor.visit(ast.parse(path.read_text(encoding="utf-8"), filename=str(path)))
        out[name] = visitor
    return out


SCAN = _scan()


def _graph(skip_allowed=True):
    graph = {name: set() for name in MODULES}
    for name, visitor in SCAN.items():
        for target, _, _ in visitor.edges:
            if skip_allowed and (name, target) in ALLOWED_CYCLE_EDGES:
                continue
            graph[name].add(target)
    return graph


def _cycles(graph):
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index, low, on_stack, stack, comps = {}, {}, set(), [], []
    counter = [0]
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            advanced = False
            for child in children:
                if child not in index:
                    index[child] = low[child] = counter[0]
                    counter[0] += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.get(child, ())))))
                    advanced = True
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                comp = []
                while True:
                    item = stack.pop()
                    on_stack.discard(item)
                    comp.append(item)
                    if item == node:
                        break
                if len(comp) > 1:
                    comps.append(sorted(comp))
    return comps


def _describe(comp):
    members = set(comp)
    lines = []
    for name in comp:
        for target, line, lazy in SCAN[name].edges:
            if target in members:
                lines.append(f"  {name}:{line} -> {target}{' (in a function)' if lazy else ''}")
    return "\n".join(sorted(set(lines)))


def test_the_scan_sees_the_project():
    assert {"core", "core.spline", "core.algebra", "core.solve", "core.analysis",
            "core.offset", "operators", "ui"} <= MODULES
    assert any(t == "core.spline" for t, _, _ in SCAN["core.algebra.operations"].edges)


def test_no_import_cycle():
    comps = _cycles(_graph())
    assert not comps, "import cycles:\n" + "\n\n".join(_describe(c) for c in comps)


def test_the_allowed_cycle_edge_is_lazy_and_still_needed():
    for source, target in ALLOWED_CYCLE_EDGES:
        edges = [e for e in SCAN[source].edges if e[0] == target]
        assert edges, f"{source} no longer imports {target}: drop it from ALLOWED_CYCLE_EDGES"
        assert all(lazy for _, _, lazy in edges), \
            f"{source} imports {target} at module level; only method-level imports are allowed"


def test_a_cycle_is_detected():
    """The checker itself: a two-module cycle and a lazy back edge are both found."""
    assert _cycles({"a": {"b"}, "b": {"a"}, "c": set()}) == [["a", "b"]]
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": set()}) == []
    assert _cycles(_graph(skip_allowed=False))  # the operator sugar cycle exists


def test_no_private_name_crosses_a_package():
    bad = []
    for name, visitor in SCAN.items():
        for target, attr, line in visitor.private:
            if package_of(target) != package_of(name):
                bad.append(f"{FILES[name].relative_to(ROOT)}:{line}: {attr} of {target}")
    assert not bad, "private names used across packages:\n" + "\n".join(sorted(bad))


@pytest.mark.parametrize("package", sorted(m for m in MODULES if _is_package(m) and m))
def test_package_faces_do_not_shadow_their_submodules(package):
    """``core.offset`` stays the package, not the function: no name a package's
    ``__init__`` binds is also one of its submodules, unless bound to that submodule."""
    tree = ast.parse(FILES[package].read_text(encoding="utf-8"))
    subs = {m.rpartition(".")[2] for m in MODULES if m.rpartition(".")[0] == package}
    bad = []
    for node in tree.body:
        if isinstance(node, ast.ImportFrom):
            source = (_resolve_relative(node.level, node.module, package) if node.level
                      else _resolve_absolute(node.module, package))
            for alias in node.names:
                bound = alias.asname or alias.name
                if bound in subs and f"{source}.{alias.name}" != f"{package}.{bound}":
                    bad.append(bound)
        elif isinstance(node, (ast.FunctionDef, ast.ClassDef)) and node.name in subs:
            bad.append(node.name)
        elif isinstance(node, ast.Assign):
            bad += [t.id for t in node.targets if isinstance(t, ast.Name) and t.id in subs]
    assert not bad, f"{package} rebinds submodule names: {bad}"


def _action_modules():
    tree = ast.parse(FILES["operators"].read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "ACTION_MODULES"
                                                for t in node.targets):
            return [f"operators.{ast.literal_eval(e)}" for e in node.value.elts]
    raise AssertionError("operators/__init__.py has no ACTION_MODULES list")


def test_action_modules_import_helpers_never_each_other():
    actions = set(_action_modules())
    assert actions <= MODULES and len(actions) >= 2
    bad = [f"{name}:{line} -> {target}" for name in sorted(actions)
           for target, line, _ in SCAN[name].edges if target in actions]
    helpers = {m for m in MODULES if package_of(m) == "operators"} - actions - {"operators"}
    bad += [f"{name}:{line} -> {target} (a helper importing an action)"
            for name in sorted(helpers) for target, line, _ in SCAN[name].edges
            if target in actions]
    assert not bad, "\n".join(bad)


def test_core_never_imports_blender_or_the_operators():
    bad = []
    for name, path in FILES.items():
        if package_of(name).split(".")[0] != "core":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level
                     else [])
            bad += [f"{name}:{node.lineno}: {n}" for n in names
                    if n.split(".")[0] in ("bpy", "mathutils", "blf", "gpu", "shapely", "pypdf")]
        bad += [f"{name} -> {t}" for t, _, _ in SCAN[name].edges
                if t.split(".")[0] in ("operators", "ui", "tests", "bench", "tools")]
    assert not bad, "\n".join(bad)


def test_no_operator_branches_on_a_property_name():
    """What differs between properties is in the registry (``PropertySpec``: colour map,
    signed, options, outputs, range label); operators and ui never compare a property id."""
    from core.analysis import PROPERTIES

    bad = []
    for name, path in FILES.items():
        if package_of(name) not in ("operators", "ui", "") and not name.startswith(
                "core.analysis.sampling"):
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Compare):
                for side in [node.left, *node.comparators]:
                    if isinstance(side, ast.Constant) and side.value in PROPERTIES:
                        bad.append(f"{FILES[name].relative_to(ROOT)}:{node.lineno}: {side.value}")
    assert not bad, "\n".join(bad)


def test_the_registry_holds_what_the_operators_need():
    from core.analysis import PROPERTIES

    for pid, spec in PROPERTIES.items():
        assert spec.label and spec.equation and spec.colormap in ("sequential", "diverging",
                                                                   "categorical"), pid
        assert spec.signed == (spec.colormap == "diverging"), pid
        assert set(spec.outputs) <= {"trichotomy_regions", "slope_bands",
                                     "developability_verdict"}, pid
        assert set(spec.options) <= {"up"}, pid
    assert "trichotomy_regions" in PROPERTIES["TRICHOTOMY"].outputs
    assert "slope_bands" in PROPERTIES["STEEPNESS"].outputs
