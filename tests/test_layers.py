"""The package's shape: one import name, and imports that go one way.

* Layers: controller <- primitives <- behaviors <- gui. A module never imports a higher layer, not
  even inside a function (lazy imports count: they are import edges all the same).
* Every import of our own code goes through ``wbosc.``: a bare ``import controller`` only works
  from a source checkout and would collide with any other package of that name.
* The plant sits behind an interface: above the controller nothing imports MuJoCo or the MuJoCo
  plant's modules, nor reads a plant's simulator internals (``plant.data`` / ``plant.model``).
* Modules use each other's public names only: nothing imports a ``_private`` name from another
  module of ours.
* A built wheel holds ``wbosc/`` and its ``.dist-info`` only.
"""

from __future__ import annotations

import ast
import subprocess
import sys
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
LAYERS = ["controller", "primitives", "behaviors", "gui"]


def _imports(source: str, package: list[str]) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in a module of ``package``, at any depth
    (inside functions too): ``import`` statements, ``from`` imports (each imported name too, so
    ``from wbosc import gui`` and ``from .. import behaviors`` count as imports of the layer), and
    ``importlib.import_module("...")`` / ``__import__("...")`` calls with a literal name."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolved against the file's own package
                base = ".".join(package[: len(package) - node.level + 1] + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            found.append((node.lineno, base))
            found += [(node.lineno, f"{base}.{alias.name}") for alias in node.names if alias.name != "*"]
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant) \
                and isinstance(node.args[0].value, str):
            function = node.func
            name = function.attr if isinstance(function, ast.Attribute) else getattr(function, "id", "")
            if name in ("import_module", "__import__"):
                found.append((node.lineno, node.args[0].value))
    return found


def _edges() -> list[tuple[str, int, str]]:
    return [(str(path.relative_to(REPO)), line, module)
            for layer in LAYERS for path in sorted((REPO / layer).rglob("*.py"))
            for line, module in _imports(path.read_text(encoding="utf-8"),
                                         ["wbosc", *path.relative_to(REPO).parent.parts])]


def test_imports_go_one_way() -> None:
    rank = {layer: index for index, layer in enumerate(LAYERS)}
    upward = []
    for file, line, module in _edges():
        parts = module.split(".")
        if parts[0] == "wbosc" and len(parts) > 1 and parts[1] in rank:
            if rank[parts[1]] > rank[Path(file).parts[0]]:
                upward.append(f"{file}:{line} imports {module}")
    assert not upward, "a lower layer imports a higher one:\n" + "\n".join(upward)


#: Modules only the controller may import: the simulator and the plant built on it.
SIMULATOR_MODULES = ("mujoco", "wbosc.controller.mujoco_plant", "wbosc.controller.mujoco_geometry",
                     "wbosc.controller.mujoco_contact_wrenches")


def _simulator_internals(source: str) -> list[tuple[int, str]]:
    """(line, text) of every ``<x>.plant.data`` / ``plant.model`` style attribute read."""
    return [(node.lineno, f"{node.value.attr if isinstance(node.value, ast.Attribute) else node.value.id}.{node.attr}")
            for node in ast.walk(ast.parse(source))
            if isinstance(node, ast.Attribute) and node.attr in ("data", "model")
            and ((isinstance(node.value, ast.Name) and node.value.id == "plant")
                 or (isinstance(node.value, ast.Attribute) and node.value.attr == "plant"))]


#: Files that import the simulator for code that does not run in wbosc: the TSID side of the
#: comparison runs in TSID's own interpreter (no wbosc there) and steps the plant's exported model.
FOREIGN_SIMULATION = {("behaviors/tools/tsid_compare.py", "mujoco")}


def test_the_plant_is_behind_its_interface() -> None:
    leaks = [f"{file}:{line} imports {module}" for file, line, module in _edges()
             if Path(file).parts[0] != "controller" and (file, module) not in FOREIGN_SIMULATION
             and any(module == name or module.startswith(name + ".") for name in SIMULATOR_MODULES)]
    for layer in LAYERS[1:]:
        for path in sorted((REPO / layer).rglob("*.py")):
            leaks += [f"{path.relative_to(REPO)}:{line} reads {text}"
                      for line, text in _simulator_internals(path.read_text(encoding="utf-8"))]
    assert not leaks, "the plant's simulator leaks above the controller:\n" + "\n".join(leaks)


def test_the_internals_scan_sees_plant_data() -> None:
    source = "x = self.runner.plant.data.xpos\ny = plant.model.opt\nz = robot.model\n"
    assert [text for _, text in _simulator_internals(source)] == ["plant.data", "plant.model"]


def _private_imports(source: str) -> list[tuple[int, str]]:
    """(line, "module.name") of every ``from wbosc... import _name``."""
    return [(node.lineno, f"{node.module}.{alias.name}") for node in ast.walk(ast.parse(source))
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("wbosc")
            for alias in node.names if alias.name.startswith("_")]


def test_no_private_names_cross_modules() -> None:
    private = [f"{path.relative_to(REPO)}:{line} imports {name}"
               for folder in [*LAYERS, "tests"] for path in sorted((REPO / folder).rglob("*.py"))
               for line, name in _private_imports(path.read_text(encoding="utf-8"))]
    assert not private, "make these public (or move them) instead:\n" + "\n".join(private)
    assert _private_imports("from wbosc.controller.x import a, _b\n") == [(1, "wbosc.controller.x._b")]


def test_own_code_is_imported_as_wbosc() -> None:
    bare = [f"{file}:{line} imports {module}" for file, line, module in _edges()
            if module.split(".")[0] in LAYERS]
    assert not bare, "use the wbosc. prefix:\n" + "\n".join(bare)


def test_the_scan_sees_lazy_and_relative_imports() -> None:
    """The scan finds every way of importing a layer (else it proves nothing): inside functions,
    relative, a layer imported as a name of its package, and by ``importlib``."""
    source = ("def f():\n    from ..gui import app\n    import wbosc.behaviors.runtime.runner\n"
              "from wbosc import gui\nfrom .. import behaviors\n"
              "import importlib\nimportlib.import_module('wbosc.gui.app')\n__import__('wbosc.behaviors')\n")
    layers = {module.split(".")[1] for _, module in _imports(source, ["wbosc", "controller"])
              if module.startswith("wbosc.") and len(module.split(".")) > 1}
    assert layers == {"gui", "behaviors"}
    for probe in ("from wbosc import gui\n", "from .. import behaviors\n",
                  "import importlib\nimportlib.import_module('wbosc.gui')\n"):
        modules = [module for _, module in _imports(probe, ["wbosc", "controller"])]
        assert any(module.split(".")[1:2] in (["gui"], ["behaviors"]) for module in modules), probe


#: The floors inside behaviors/, lowest first: the skill file (format), running a skill (runtime),
#: a run to files (headless), over the wire (live) or into a recording (recording), the tools built on them,
#: the command line.
BEHAVIOR_FLOORS = [("format",), ("runtime",), ("headless", "live", "recording"), ("tools",), ("cli",)]


def test_behavior_floors_go_one_way() -> None:
    floor = {name: index for index, names in enumerate(BEHAVIOR_FLOORS) for name in names}
    upward = []
    for file, line, module in _edges():
        parts, here = module.split("."), Path(file).parts
        if here[0] != "behaviors" or len(here) < 2 or parts[:2] != ["wbosc", "behaviors"] or len(parts) < 3:
            continue
        own, other = Path(here[1]).stem, parts[2]
        if own in floor and other in floor and own not in BEHAVIOR_FLOORS[floor[other]] and floor[other] >= floor[own]:
            upward.append(f"{file}:{line} imports {module}")
    assert not upward, "a floor of behaviors/ imports one at its level or above:\n" + "\n".join(upward)
    entries = {p.name for p in (REPO / "behaviors").iterdir() if p.name != "__pycache__"}
    assert entries == {"__init__.py", "FORMAT.md", "skill.schema.json", "cli.py", *floor} - {"cli"}, \
        "behaviors/ holds its floors, the command line and the format's documents only"


def test_wheel_holds_only_wbosc(tmp_path: Path) -> None:
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(REPO), "--no-deps", "-q", "-w", str(tmp_path)],
                   check=True, capture_output=True, timeout=300)
    (wheel,) = tmp_path.glob("wbosc-*.whl")
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
    tops = {name.split("/")[0] for name in names}
    assert {top for top in tops if not top.endswith(".dist-info")} == {"wbosc"}
    assert "wbosc/controller/robots/g1.yaml" in names and "wbosc/behaviors/skill.schema.json" in names
    assert "wbosc/gui/cli.py" in names and "wbosc/primitives/tasks/com_task.py" in names
