"""The package layout keeps its promises: imports go one way, no private names cross modules,
the flat API holds what a script needs, and the README's example stays short."""

import ast
import pathlib
import re

import pytest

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
    bad.write_text("import importlib\nimportlib.import_module('planners.cli')\n")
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

    for name in ("load_robot", "load_base", "Plane", "Sinusoid", "ElevationMap", "parse_terrain",
                 "State", "stability_map", "StabilityMap", "ContactModel", "Constraints",
                 "Trajectory", "AccelerationGrid", "default_grid", "count_fac"):
        assert name in mf.__all__ and hasattr(mf, name), name
    for name in ("plan", "PlannerConfig", "compare", "compare_locked", "load_scenario",
                 "run_demo"):
        assert name in planners.__all__ and hasattr(planners, name), name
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
