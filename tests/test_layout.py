"""The package layout keeps its promises: imports go one way, no private names cross modules,
the flat API holds what a script needs, and the README's example stays short."""

import ast
import functools
import pathlib
import re

import pytest

from planners.tools.import_graph import cycles, import_graph, module_paths
from planners.tools.import_graph import main as import_graph_main

ROOT = pathlib.Path(__file__).resolve().parents[1]
SOURCES = sorted((ROOT / "mm_fac").rglob("*.py")) + sorted((ROOT / "planners").rglob("*.py"))


def _tree(path):
    return ast.parse(path.read_text(), filename=str(path))


def _module_name(path):
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


@pytest.mark.parametrize("path", sorted((ROOT / "mm_fac").rglob("*.py")),
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_mm_fac_never_imports_planners(path):
    text = path.read_text()
    for node in ast.walk(_tree(path)):
        if isinstance(node, ast.Import):
            assert not any(a.name.split(".")[0] == "planners" for a in node.names), path
        elif isinstance(node, ast.ImportFrom):
            assert (node.module or "").split(".")[0] != "planners", path
    # not even by string (importlib, entry points): no literal naming the package
    assert not re.search(r"""['"]planners(\.|['"])""", text), path


def test_the_checker_sees_a_planners_import(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("import importlib\nimportlib.import_module('planners.cli.plan')\n")
    with pytest.raises(AssertionError):
        test_mm_fac_never_imports_planners(bad)


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_private_name_crosses_a_module(path):
    """``from X import _name`` only within one module's own package-private helpers: never."""
    for node in ast.walk(_tree(path)):
        if isinstance(node, ast.ImportFrom) and node.module != "__future__":
            private = [a.name for a in node.names
                       if a.name.startswith("_") and not a.name.startswith("__")]
            assert not private, f"{_module_name(path)} imports {private} from {node.module}"


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_private_attribute_of_another_module(path):
    """``module._name`` of an imported project module: a private name by another road."""
    tree = _tree(path)
    modules = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            modules |= {(a.asname or a.name).split(".")[0] for a in node.names
                        if a.name.split(".")[0] in ("mm_fac", "planners")}
        elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] in (
                "mm_fac", "planners"):
            modules |= {a.asname or a.name for a in node.names}
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id in modules and node.attr.startswith("_")
                and not node.attr.startswith("__")):
            raise AssertionError(f"{path.name} uses {node.value.id}.{node.attr}")


def test_flat_api_has_what_a_script_needs():
    import mm_fac as mf
    import planners

    for name in ("load_robot", "robot_names", "Plane", "Sinusoid", "ElevationMap", "parse_terrain",
                 "State", "stability_map", "StabilityMap", "ContactModel", "Constraints",
                 "Trajectory", "AccelerationGrid", "default_grid", "flat_ground_fac",
                 "normalized_estimate", "record_trajectory", "retime", "optimize_trajectory"):
        assert name in mf.__all__ and hasattr(mf, name), name
    for name in ("plan", "PlannerConfig", "compare", "compare_locked", "load_scenario",
                 "list_scenarios", "run_plan", "run_demo", "load_study", "run_study"):
        assert name in planners.__all__ and hasattr(planners, name), name
    # the harness's helpers and the layers' internal types stay in their modules
    for name in ("limit_rows", "fac_along", "robot_and_start", "summary", "get_metric", "Job"):
        assert name not in planners.__all__ and not hasattr(planners, name), name
    for name in ("Posture", "BaseMotion", "Wrench", "ContactForces", "as_contact_model",
                 "state_fac", "stability_map_batch"):
        assert name not in mf.__all__ and not hasattr(mf, name), name
    assert sorted(mf.__all__) == sorted(set(mf.__all__))


def test_readme_example_needs_at_most_three_imports():
    readme = (ROOT / "README.md").read_text()
    example = re.findall(r"```python\n(.*?)```", readme, flags=re.S)[0]
    imports = [n for n in ast.walk(ast.parse(example))
               if isinstance(n, ast.Import | ast.ImportFrom)]
    assert 1 <= len(imports) <= 3
    assert {a.name for n in imports for a in n.names} >= {"mm_fac", "planners"}


def test_console_script_lives_in_planners():
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["scripts"]["mm-fac"] == "planners.cli:main"
    from planners.cli import main

    with pytest.raises(SystemExit) as exit_info:
        main(["plan", "--help"])
    assert exit_info.value.code == 0


def test_the_checker_sees_a_private_attribute(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("from mm_fac import robot as r\nr._resolve_arm('paper')\n")
    with pytest.raises(AssertionError, match="r._resolve_arm"):
        test_no_private_attribute_of_another_module(bad)


def test_every_package_is_shipped():
    """A folder with an ``__init__.py`` missing from pyproject's packages is not installed."""
    import tomllib

    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    shipped = set(setuptools["packages"])
    found = {_module_name(p) for top in ("mm_fac", "planners")
             for p in (ROOT / top).rglob("__init__.py")}
    assert found <= shipped, sorted(found - shipped)


# --- the import graph: no cycle anywhere, every import going down the layers ----------------

LAYERS = (
    ("mm_fac.conventions", "mm_fac.errors", "mm_fac.files", "mm_fac.processes", "mm_fac.vectors",
     "mm_fac.version"),
    ("mm_fac.fac",),
    ("mm_fac.world", "mm_fac.robot"),
    ("mm_fac.motion",),
    ("mm_fac.physics",),
    ("mm_fac.stability",),
    ("mm_fac.trajectory", "mm_fac.recording"),
    ("mm_fac.timescaling",),
    ("mm_fac.optimize",),
    ("mm_fac.sim",),
    ("mm_fac.viz",),
    ("mm_fac",),
    ("planners.algorithms",),
    ("planners.experiments",),
    ("planners.studies",),
    ("planners.missions",),
    ("planners",),
    ("planners.cli",),
    ("planners.tools",),
)
"""Bottom to top: a module may import its own layer's modules and those below, never above.

The flat API (``planners``) sits below the command line, which is a thin layer over it."""

MODULES = {_module_name(p): p for p in SOURCES}


def _layer(module):
    best = None
    for index, prefixes in enumerate(LAYERS):
        for prefix in prefixes:
            if module == prefix or module.startswith(prefix + "."):
                if best is None or len(prefix) > best[1]:
                    best = (index, len(prefix))
    return None if best is None else best[0]


@functools.cache
def project_graph():
    return import_graph(MODULES)


def test_no_import_cycle():
    assert cycles(project_graph()) == []


def test_the_cycle_check_sees_a_cycle_through_a_function_level_import(tmp_path):
    files = {"mm_fac/__init__.py": "from mm_fac.recording import record_trajectory\n",
             "mm_fac/recording.py": "from mm_fac import __version__\n",
             "mm_fac/fac/__init__.py": "",
             "mm_fac/fac/counting.py": "from mm_fac.fac.grid import AccelerationGrid\n",
             "mm_fac/fac/grid.py": "def f():\n    from mm_fac.fac import counting  # hidden\n",
             "planners/__init__.py": "import mm_fac\n"}
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    graph = import_graph(module_paths(tmp_path))
    assert cycles(graph) == [["mm_fac", "mm_fac.recording"],
                             ["mm_fac.fac.counting", "mm_fac.fac.grid"]]
    assert import_graph_main([str(tmp_path)]) == 1 and import_graph_main([str(ROOT)]) == 0


def test_every_module_has_a_layer():
    assert [m for m in MODULES if _layer(m) is None] == []


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_go_down_the_layers(module):
    upward = sorted(m for m in project_graph()[module] if _layer(m) > _layer(module))
    assert not upward, f"{module} (layer {_layer(module)}) imports {upward} from above"


def test_the_library_holds_no_argparse():
    found = [str(p.relative_to(ROOT)) for p in (ROOT / "mm_fac").rglob("*.py")
             if "argparse" in p.read_text()]
    assert found == []
