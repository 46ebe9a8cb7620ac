"""Architecture: data flows one way (scene → engine → run directory → observables → comparison), so no module
of ``reference/`` or ``yade_scenes/`` imports ``compare``, and no two modules import each other, directly or
through others. Inside ``compare/`` the rooms keep their boundaries (:data:`ROOM_BOUNDARIES`): observables
are computed from run outputs alone, running work knows nothing of what is analysed, and neither the
benchmarks nor the viewers reach into the studies.

The import graph is read from the source with :mod:`ast` (nothing is imported): every ``import`` and ``from
... import`` statement counts, at module level or inside a function, relative ones resolved against the
module's package. ``from package import name`` is an edge to ``package.name`` when that is a module of the
project, else to ``package``. Imports of modules outside the project (numpy, yade, ...) are not edges.
The checks are tried on small synthetic graphs first, so that each is known to fail when it should.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("reference", "yade_scenes", "compare", "tests")
LOWER_LAYERS = ("reference", "yade_scenes")  # neither may import this one:
UPPER_LAYER = "compare"
# room of compare/ → the rooms it must not import
ROOM_BOUNDARIES = {
    "compare.observables": ("compare.crossval", "compare.execution", "compare.bench", "compare.viewers",
                            "compare.studies", "compare.reproduce", "compare.cli"),
    "compare.execution": ("compare.crossval", "compare.bench", "compare.viewers", "compare.studies",
                          "compare.reproduce", "compare.cli"),
    "compare.crossval": ("compare.bench", "compare.viewers", "compare.studies", "compare.reproduce", "compare.cli"),
    "compare.bench": ("compare.crossval", "compare.viewers", "compare.studies", "compare.reproduce", "compare.cli"),
    "compare.viewers": ("compare.crossval", "compare.execution", "compare.bench", "compare.studies", "compare.reproduce",
                        "compare.cli"),
    "compare.studies": ("compare.bench", "compare.reproduce", "compare.cli"),
    # an engine, like reference/ and yade_scenes/: it writes run directories and reads nothing of what is analysed
    "compare.lammps": ("compare.observables", "compare.crossval", "compare.execution", "compare.bench",
                       "compare.viewers", "compare.studies", "compare.reproduce", "compare.cli"),
}


def module_name(path: Path, root: Path) -> str:
    """``reference/scenes/schema.py`` → ``reference.scenes.schema``; a package's ``__init__`` is the package."""
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def project_modules(root: Path) -> dict[str, Path]:
    """Module name → source file, for every ``.py`` file of the project's packages."""
    return {module_name(p, root): p for package in PACKAGES for p in sorted((root / package).rglob("*.py"))}


def imported_names(source: str, module: str, is_package: bool) -> list[str]:
    """Every dotted name that ``source`` (the text of ``module``) imports, anywhere in it: ``import a.b`` gives
    ``a.b``; ``from a import b`` gives ``a.b`` (the caller keeps it only if it is a module, else ``a``)."""
    package = module if is_package else module.rpartition(".")[0]
    names = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            names += [f"{base}.{alias.name}" for alias in node.names]
    return names


def import_graph(sources: dict[str, tuple[str, bool]]) -> dict[str, set[str]]:
    """Module → the project modules it imports; ``sources``: module → (source text, is it a package)."""
    graph = {}
    for module, (text, is_package) in sources.items():
        targets = set()
        for name in imported_names(text, module, is_package):
            # ``from a import b``: an edge to a.b if that is a module, else (b is a name in a) to a
            while name and name not in sources:
                name = name.rpartition(".")[0] if name.count(".") else ""
            if name and name != module:
                targets.add(name)
        graph[module] = targets
    return graph


def project_graph() -> dict[str, set[str]]:
    modules = project_modules(ROOT)
    return import_graph({m: (p.read_text(), p.name == "__init__.py") for m, p in modules.items()})


def layer_violations(graph: dict[str, set[str]]) -> list[str]:
    """'a imports b' for every module of a lower layer that imports the upper layer."""
    def layer(name):
        return name.split(".")[0]
    return sorted(f"{m} imports {t}" for m, targets in graph.items() if layer(m) in LOWER_LAYERS
                  for t in targets if layer(t) == UPPER_LAYER)


def in_room(module: str, room: str) -> bool:
    return module == room or module.startswith(room + ".")


def boundary_violations(graph: dict[str, set[str]], boundaries: dict = ROOM_BOUNDARIES) -> list[str]:
    """'a imports b' for every module of a room that imports a room its boundary excludes."""
    return sorted(f"{m} imports {t}" for m, targets in graph.items() for room, banned in boundaries.items()
                  if in_room(m, room) for t in targets if any(in_room(t, b) for b in banned))


def find_cycle(graph: dict[str, set[str]]) -> list[str]:
    """One import cycle as [a, b, ..., a], or [] when the graph is acyclic (iterative depth-first search)."""
    state: dict[str, int] = {}  # 1: on the current path, 2: finished
    for start in sorted(graph):
        if state.get(start):
            continue
        path, stack = [start], [iter(sorted(graph[start]))]
        state[start] = 1
        while stack:
            nxt = next(stack[-1], None)
            if nxt is None:
                state[path.pop()] = 2
                stack.pop()
            elif state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            elif not state.get(nxt):
                state[nxt] = 1
                path.append(nxt)
                stack.append(iter(sorted(graph.get(nxt, ()))))
    return []


def synthetic(**modules: str) -> dict[str, set[str]]:
    """The graph of made-up modules: keyword = module name with '__' for '.', value = its source."""
    return import_graph({name.replace("__", "."): (text, False) for name, text in modules.items()})


def test_graph_reader_sees_every_kind_of_import():
    graph = synthetic(reference__engine="from . import walls\nfrom .forces import ForceField\n"
                                        "def f():\n    from compare.jobs import Job\n",
                      reference__walls="import numpy\n", reference__forces="from reference import walls\n",
                      compare__jobs="import reference.engine as e\n")
    assert graph == {"reference.engine": {"reference.walls", "reference.forces", "compare.jobs"},
                     "reference.walls": set(), "reference.forces": {"reference.walls"},
                     "compare.jobs": {"reference.engine"}}


def test_checks_fail_on_a_bad_synthetic_graph():
    """A lower layer importing compare inside a function, and a three-module cycle, are both found."""
    bad = synthetic(reference__engine="def run():\n    from compare import jobs\n",
                    compare__jobs="from compare.sweep_jobs import Sweep\n",
                    compare__sweep_jobs="from .executors import execute\n",
                    compare__executors="from compare import jobs\n")
    assert layer_violations(bad) == ["reference.engine imports compare.jobs"]
    assert find_cycle(bad) == ["compare.executors", "compare.jobs", "compare.sweep_jobs", "compare.executors"]
    good = synthetic(reference__engine="import numpy\n", compare__jobs="from reference import engine\n")
    assert layer_violations(good) == [] and find_cycle(good) == []
    rooms = synthetic(compare__viewers__movie="from compare.execution.jobs import Job\n",
                      compare__execution__jobs="from compare.observables import heap\n",
                      compare__observables__heap="import numpy\n")
    assert boundary_violations(rooms) == ["compare.viewers.movie imports compare.execution.jobs"]


@pytest.fixture(scope="module")
def graph():
    graph = project_graph()
    assert {"reference.engine", "yade_scenes.runner", "compare.execution.jobs"} <= graph.keys()  # the walk found the tree
    return graph


def test_reference_and_yade_scenes_never_import_compare(graph):
    assert layer_violations(graph) == []


def test_no_import_cycle_in_the_project(graph):
    assert find_cycle(graph) == []


def test_the_rooms_of_compare_keep_their_boundaries(graph):
    assert boundary_violations(graph) == []


def test_compare_has_few_top_level_modules_and_each_room_says_its_job():
    top = sorted(p.stem for p in (ROOT / "compare").glob("*.py") if p.stem not in ("__init__", "__main__"))
    assert len(top) <= 8, top
    for room in [p for p in (ROOT / "compare").iterdir() if p.is_dir() and (p / "__init__.py").exists()]:
        assert ast.get_docstring(ast.parse((room / "__init__.py").read_text())), f"{room} has no docstring"
