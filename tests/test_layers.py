"""Layers import downward only; bravo_sim never imports dm_control."""

import ast
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent


def test_import_bravo_sim_does_not_import_dm_control():
    code = "import sys, bravo_sim, bravo_sim.water.forces, bravo_sim.water.strip_theory, bravo_sim.mjcf.modelgen; print('dm_control' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "False"


def test_import_bravo_sim_imports_neither_mujoco_nor_numpy():
    code = "import sys, bravo_sim; print(sorted({'mujoco', 'numpy'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]"


def test_every_name_of_the_public_api_resolves():
    import bravo_sim

    missing = [name for name in bravo_sim.__all__ if not hasattr(bravo_sim, name)]
    assert not missing
    assert sorted(dir(bravo_sim)) == sorted(bravo_sim.__all__)


def _imports(folder: str) -> set[str]:
    """Modules imported by the files of a repository folder, as 'bravo_sim.tasks', 'mujoco', ..."""
    names = set()
    for path in (ROOT / folder).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {alias.name for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module)
    return names


def _uses(names: set[str], package: str) -> set[str]:
    return {n for n in names if n == package or n.startswith(package + ".")}


def test_bravo_sim_knows_nothing_of_controllers_or_tasks():
    imported = _imports("bravo_sim")
    assert not _uses(imported, "bravo_sim.controllers") | _uses(imported, "bravo_sim.tasks") | _uses(imported, "dm_control")


def test_controllers_do_not_import_tasks():
    assert not _uses(_imports("controllers"), "bravo_sim.tasks")


def test_nothing_is_installed_or_imported_under_a_generic_top_level_name():
    import tomllib

    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert all(p == "bravo_sim" or p.startswith("bravo_sim.") for p in config["packages"])
    assert all(m.startswith("bravo_sim_") for m in config.get("py-modules", []))  # the script's entry
    for folder in ("bravo_sim", "controllers", "tasks", "tests", "benchmarks"):
        top = {n.split(".")[0] for n in _imports(folder)}
        assert not top & {"tasks", "controllers"}, folder


def _module_graph() -> dict[str, set[str]]:
    """Module -> the modules it imports (anywhere in it, inside functions too), over the
    installed packages: bravo_sim, and controllers and tasks as bravo_sim.controllers/.tasks."""
    modules = {}
    for folder, package in (("bravo_sim", "bravo_sim"), ("controllers", "bravo_sim.controllers"), ("tasks", "bravo_sim.tasks")):
        for path in (ROOT / folder).rglob("*.py"):
            parts = [p for p in path.relative_to(ROOT / folder).with_suffix("").parts if p != "__init__"]
            modules[".".join([package, *parts])] = path
    graph = {}
    for name, path in modules.items():
        graph[name] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [node.module, *(f"{node.module}.{alias.name}" for alias in node.names)]
            else:
                continue
            for target in targets:
                while target and target not in modules:
                    target = target.rpartition(".")[0]
                if target and target != name and not name.startswith(target + "."):  # a package's own __init__ is not a cycle
                    graph[name].add(target)
    return graph


def test_no_import_cycle_not_even_inside_functions():
    graph = _module_graph()
    state: dict[str, str] = {}

    def visit(name: str, path: list[str]) -> list[str] | None:
        state[name] = "open"
        for target in sorted(graph[name]):
            if state.get(target) == "open":
                return path + [name, target]
            if target not in state and (cycle := visit(target, path + [name])):
                return cycle
        state[name] = "done"
        return None

    for name in sorted(graph):
        if name not in state:
            assert (cycle := visit(name, [])) is None, " -> ".join(cycle)


LAYERS = (
    # Bottom to top: a module imports from its own layer and the layers below it, never above.
    ("bravo_sim.errors", "bravo_sim.names", "bravo_sim.limits", "bravo_sim.scene"),  # light: no numpy, no MuJoCo
    ("bravo_sim.arm",),  # the arm's tables, records and kinematics
    ("bravo_sim.model_files", "bravo_sim.model", "bravo_sim.sensors", "bravo_sim.runtime",  # loading, process plumbing
     "bravo_sim.reach"),  # Reach's serial protocol: IDs, wire format, devices as joints
    ("bravo_sim.water", "bravo_sim"),  # what the water does; the package's lazy API (model and water names)
    ("bravo_sim.mjcf", "bravo_sim.planning", "bravo_sim.force_torque"),  # the model generator; where the arm goes and when; the F/T sensor on a built model
    ("bravo_sim.recording",),  # what a run records, logs and streams
    ("bravo_sim.controllers",),
    ("bravo_sim.tasks.scenarios",),  # case studies as plans
    ("bravo_sim.tasks.run",),  # one run: request, loop, metrics
    ("bravo_sim.tasks.outputs",),  # plots, video, progress
    ("bravo_sim.tasks.serve",),  # the simulated arm served over Reach's protocol
    ("bravo_sim.tasks.suite", "bravo_sim.tasks.gym", "bravo_sim.tasks.sweep"),  # the dm_control suite, as Gymnasium envs; batch runs
    ("bravo_sim.tasks.studies",),  # reach map, water demo, bench
    ("bravo_sim.tasks.cli", "bravo_sim.tasks"),  # the command line
)
"""The architecture (README, "The house"): what may import what."""


def _layer(module: str) -> int:
    best, level = "", None
    for i, layer in enumerate(LAYERS):
        for prefix in layer:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > len(best):
                best, level = prefix, i
    assert level is not None, f"{module} is in no layer of LAYERS"
    return level


def test_layers_import_downward_only_as_the_readme_draws_them():
    upward = [f"{name} (layer {_layer(name)}) imports {target} (layer {_layer(target)})"
              for name, targets in sorted(_module_graph().items()) for target in sorted(targets) if _layer(target) > _layer(name)]
    assert not upward, "\n".join(upward)


def test_the_readme_draws_the_layers_the_test_holds():
    readme = (ROOT / "README.md").read_text()
    section = readme[readme.index("## The house"):]
    section = section[: section.index("\n## ", 4)]
    for layer in LAYERS:
        for prefix in layer:
            shown = prefix.replace("bravo_sim.tasks", "tasks").replace("bravo_sim.controllers", "controllers")
            assert f"`{shown}" in section, f"README's architecture section does not show {shown}"


FOLDERS = ("bravo_sim", "controllers", "tasks")
MAX_MODULE_LINES, MAX_FUNCTION_LINES, MAX_MODULES_PER_FOLDER = 400, 80, 12
"""The house's sizes (README, "The house"): what a reader can hold at once."""


def _library_files() -> list[pathlib.Path]:
    return sorted(p for folder in FOLDERS for p in (ROOT / folder).rglob("*.py"))


def test_no_module_no_function_and_no_folder_is_too_big():
    too_big = []
    for path in _library_files():
        text = path.read_text()
        if len(text.splitlines()) > MAX_MODULE_LINES:
            too_big.append(f"{path.relative_to(ROOT)}: {len(text.splitlines())} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES:
                too_big.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name}: {node.end_lineno - node.lineno + 1} lines")
    for folder in {p.parent for p in _library_files()}:
        modules = [p for p in folder.glob("*.py") if p.name != "__init__.py"]
        if len(modules) > MAX_MODULES_PER_FOLDER:
            too_big.append(f"{folder.relative_to(ROOT)}: {len(modules)} modules")
    assert not too_big, "\n".join(too_big)


def test_no_module_imports_another_modules_private_names():
    private = []
    for path in _library_files():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("bravo_sim"):
                private += [f"{path.relative_to(ROOT)}: from {node.module} import {a.name}" for a in node.names if a.name.startswith("_")]
    assert not private, "\n".join(private)
