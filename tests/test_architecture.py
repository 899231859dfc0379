"""The package's shape: the import graph follows the pipeline, modules and functions stay small.

Read from the source with :mod:`ast`, function-level imports included: a stage may import
only stages before it (or beside it, without a cycle); no module but the numba kernels
grows past 600 lines and no plain function past 80; nothing compares strings to tell a
mesh from a point cloud.
"""

from __future__ import annotations

import ast
import pathlib

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "softgrasp"
KERNELS = "softgrasp._kernels"
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 80

# Each module's stage, in pipeline order; a module may import its own stage or earlier ones.
STAGES = [
    ("foundation", ["softgrasp", "softgrasp._validation", "softgrasp.units",
                    "softgrasp.parameters", "softgrasp.records", "softgrasp.shapes",
                    "softgrasp._kernels", "softgrasp.outputs", "softgrasp._vectors"]),
    ("geometry", ["softgrasp.moments", "softgrasp.objects", "softgrasp.gripper",
                  "softgrasp.surface"]),
    ("quadric fit", ["softgrasp.quadric"]),
    ("segmentation", ["softgrasp.segmentation"]),
    ("contact", ["softgrasp.contact"]),
    ("grasp postures", ["softgrasp.postures"]),
    ("quality", ["softgrasp.quality"]),
    ("planner", ["softgrasp.planner"]),
    ("reports", ["softgrasp.report", "softgrasp.poses", "softgrasp.plan_json",
                 "softgrasp.compare", "softgrasp.viz", "softgrasp.plan_figures"]),
    ("applications", ["softgrasp.simulate", "softgrasp.simulate.drake_model",
                      "softgrasp.simulate.drake_rig", "softgrasp.simulate.drake_engine",
                      "softgrasp.sweep", "softgrasp.cli",
                      "softgrasp.cli_options", "softgrasp.cli_grippers",
                      "softgrasp.show", "softgrasp.cli_show", "softgrasp.cli_simulate",
                      "softgrasp.__main__"]),
]


def module_name(path: pathlib.Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


MODULES = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def stage_of(name: str) -> int:
    best = None
    for index, (_, prefixes) in enumerate(STAGES):
        for prefix in prefixes:
            if (name == prefix or name.startswith(prefix + ".")) and (
                    best is None or len(prefix) > best[1]):
                best = (index, len(prefix))
    assert best is not None, f"{name} is in no stage: add it to STAGES"
    return best[0]


def imported_modules(name: str) -> set:
    """Every softgrasp module ``name`` imports, at any depth of its code, with the
    packages Python imports on the way (a submodule's parent packages)."""
    tree = ast.parse(MODULES[name].read_text(encoding="utf-8"))
    base = name.split(".") if is_package(name) else name.split(".")[:-1]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            root = (".".join(base[: len(base) - node.level + 1]) if node.level
                    else node.module or "")
            if node.level and node.module:
                root = f"{root}.{node.module}"
            targets = [root] + [f"{root}.{alias.name}" for alias in node.names]
        else:
            continue
        for target in targets:
            if target in MODULES:
                found.add(target)
    with_parents = set()
    for target in found:
        parts = target.split(".")
        with_parents.update(".".join(parts[:i]) for i in range(1, len(parts) + 1))
    return {m for m in with_parents if m in MODULES and m != name}


GRAPH = {name: imported_modules(name) for name in MODULES}


def test_no_stage_imports_a_later_one():
    wrong = [f"{a} ({STAGES[stage_of(a)][0]}) imports {b} ({STAGES[stage_of(b)][0]})"
             for a, targets in GRAPH.items() for b in targets
             if stage_of(b) > stage_of(a) and not _is_parent(b, a)]
    assert not wrong, "\n".join(wrong)


def _is_parent(package: str, module: str) -> bool:
    return module.startswith(package + ".")


def test_the_import_graph_has_no_cycle():
    # A submodule's import of its own parent package is how Python imports it, not a
    # dependency of the code, so it is left out.
    edges = {a: {b for b in targets if not _is_parent(b, a)} for a, targets in GRAPH.items()}
    state, stack, cycles = {}, [], []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(edges[node]):
            if state.get(nxt) == "open":
                cycles.append(stack[stack.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = "done"

    for node in sorted(edges):
        if node not in state:
            visit(node)
    assert not cycles, "\n".join(" -> ".join(c) for c in cycles)


def _is_numba(node) -> bool:
    for decorator in node.decorator_list:
        target = decorator.func if isinstance(decorator, ast.Call) else decorator
        if getattr(target, "id", getattr(target, "attr", "")) in ("njit", "jit"):
            return True
    return False


@pytest.mark.parametrize("name", sorted(MODULES))
def test_modules_and_functions_stay_small(name):
    source = MODULES[name].read_text(encoding="utf-8")
    if name != KERNELS:
        assert len(source.splitlines()) <= MAX_MODULE_LINES, f"{name} is too long"
    long = [f"{node.name} ({node.end_lineno - node.lineno + 1} lines)"
            for node in ast.walk(ast.parse(source))
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and not _is_numba(node)
            and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES]
    assert not long, f"{name}: " + ", ".join(long)


KIND_NAMES = {"element", "kind", "element_name"}
KIND_WORDS = {"point_cloud", "mesh", "cloud", "face", "faces", "point", "points"}


def _names_a_kind(node) -> bool:
    name = getattr(node, "attr", getattr(node, "id", None))
    return name in KIND_NAMES


def kind_tests(tree) -> list:
    """Comparisons of a surface's kind to a string (``loaded.element == "point"``,
    ``kind == "point_cloud"``) and ``getattr(x, "element", ...)`` look-ups."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            operands = [node.left, *node.comparators]
            words = {o.value for o in operands if isinstance(o, ast.Constant)
                     and isinstance(o.value, str)}
            if "point_cloud" in words or (words & KIND_WORDS
                                          and any(_names_a_kind(o) for o in operands)):
                found.append(f"line {node.lineno}: {ast.unparse(node)}")
        if (isinstance(node, ast.Call) and getattr(node.func, "id", "") == "getattr"
                and len(node.args) >= 2 and isinstance(node.args[1], ast.Constant)
                and node.args[1].value in KIND_NAMES):
            found.append(f"line {node.lineno}: {ast.unparse(node)}")
    return found


@pytest.mark.parametrize("name", sorted(MODULES))
def test_nothing_compares_strings_to_tell_a_mesh_from_a_cloud(name):
    found = kind_tests(ast.parse(MODULES[name].read_text(encoding="utf-8")))
    assert not found, f"{name}: " + "; ".join(found)


def test_the_checks_can_disagree():
    """The graph reader sees function-level and relative imports, and the stage order
    rejects a backward import."""
    assert "softgrasp.surface.reconstruct" in GRAPH["softgrasp.surface.cloud"]
    assert "softgrasp.objects" in GRAPH["softgrasp.surface.mesh"]  # imported in a function
    assert stage_of("softgrasp.planner.stages") > stage_of("softgrasp.segmentation")
    assert stage_of("softgrasp.surface.views") == stage_of("softgrasp.surface")
    old = ("cloud = getattr(loaded, 'element', 'face') == 'point'\n"
           "if data['mesh'].get('kind') == 'point_cloud': pass\n"
           "if surface.element_name == 'points': pass\n"
           "if quadrature == 'point': pass\n")
    found = kind_tests(ast.parse(old))
    assert sorted(f.split(":")[0] for f in found) == ["line 1", "line 2", "line 3"]  # not 4


def _is_public_function(node, owner: str | None) -> bool:
    if node.name.startswith("_") and node.name != "__init__":
        return False
    return not _is_numba(node) and (owner is None or not owner.startswith("_"))


def unannotated(tree) -> list:
    """Public functions and methods with a parameter or return value left unannotated."""
    found = []

    def check(fn, owner=None):
        if not _is_public_function(fn, owner):
            return
        args = fn.args.posonlyargs + fn.args.args + fn.args.kwonlyargs
        args += [a for a in (fn.args.vararg, fn.args.kwarg) if a is not None]
        bare = [a.arg for a in args if a.annotation is None and a.arg not in ("self", "cls")]
        if bare or (fn.returns is None and fn.name != "__init__"):
            found.append(f"{owner + '.' if owner else ''}{fn.name} (line {fn.lineno})")

    for node in tree.body:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            check(node)
        elif isinstance(node, ast.ClassDef):
            for sub in node.body:
                if isinstance(sub, ast.FunctionDef | ast.AsyncFunctionDef):
                    check(sub, node.name)
    return found


@pytest.mark.parametrize("name", sorted(MODULES))
def test_every_public_function_has_type_hints(name):
    found = unannotated(ast.parse(MODULES[name].read_text(encoding="utf-8")))
    assert not found, f"{name}: " + ", ".join(found)


def test_the_hint_check_can_disagree():
    code = "def f(x: int) -> int: ...\ndef g(x): ...\ndef _h(x): ...\nclass A:\n" \
           "    def m(self, y: str): ...\n"
    assert unannotated(ast.parse(code)) == ["g (line 2)", "A.m (line 5)"]


@pytest.mark.parametrize("tool", ["mypy", "ruff"])
def test_the_type_checker_and_the_linter_run_clean(tool):
    import shutil
    import subprocess
    import sys

    executable = shutil.which(tool, path=str(pathlib.Path(sys.executable).parent))
    if executable is None:
        pytest.skip(f"{tool} is not installed (pip install -e '.[dev]')")
    command = [executable] if tool == "mypy" else [executable, "check", str(PACKAGE)]
    done = subprocess.run(command, cwd=PACKAGE.parent, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
