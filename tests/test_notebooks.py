"""The teaching notebooks run end to end and show what they promise.

Each notebook in ``notebooks/`` is executed with nbclient on a ``python3`` kernel of this
interpreter (a kernelspec written into a temporary ``JUPYTER_PATH``, so a user-level
``python3`` kernel of another Python cannot be picked up), in a temporary working folder. The
tests check that no cell errored, that the key outputs exist, that the notebooks are stored
without outputs, and that running them writes no output file (figure, page, trajectory, table)
into the repository. Source files are not watched: they may change while the tests run.
"""

import json
import os
import pathlib
import re
import sys
import time

import nbformat
import pytest
from nbclient import NotebookClient

ROOT = pathlib.Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
NAMES = ("01_quickstart", "02_plan_and_compare", "03_mobile_manipulator")
# one kernel at a time: jupyter_client picks a kernel's five ports by binding port 0 and closing
# it, so kernels started at once by two processes can be handed the same port
pytestmark = pytest.mark.xdist_group("notebook-kernels")
CELL_TIMEOUT = 300  # [s] per cell
SKIP_DIRS = {".git", "__pycache__", ".pytest_cache", ".ruff_cache", ".hypothesis", "build",
             "dist"}
OUTPUT_SUFFIXES = {".png", ".svg", ".pdf", ".html", ".htm", ".npz", ".npy", ".csv", ".md",
                   ".json"}


def _repo_outputs():
    """Files of the repository a notebook could write, outside caches and build folders."""
    files = set()
    for folder, dirs, names in os.walk(ROOT):
        dirs[:] = [d for d in dirs if d not in SKIP_DIRS and not d.endswith(".egg-info")]
        files.update(pathlib.Path(folder, n).relative_to(ROOT).as_posix() for n in names
                     if pathlib.Path(n).suffix.lower() in OUTPUT_SUFFIXES)
    return files


def _kernel_env(tmp_path, monkeypatch):
    """A ``python3`` kernelspec running this interpreter; IPython's files in ``tmp_path``."""
    spec_dir = tmp_path / "jupyter" / "kernels" / "python3"
    spec_dir.mkdir(parents=True)
    spec = {"argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
            "display_name": "Python 3", "language": "python"}
    (spec_dir / "kernel.json").write_text(json.dumps(spec))
    monkeypatch.setenv("JUPYTER_PATH", str(tmp_path / "jupyter"))
    monkeypatch.setenv("IPYTHONDIR", str(tmp_path / "ipython"))
    monkeypatch.setenv("MPLBACKEND", "Agg")  # the notebooks switch to inline themselves
    # The kernel runs in a scratch folder: import this checkout, not whichever one is installed.
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, (str(ROOT),
                                                                   os.environ.get("PYTHONPATH")))))


def _execute(name, tmp_path, monkeypatch):
    _kernel_env(tmp_path, monkeypatch)
    work = tmp_path / "work"
    work.mkdir()
    notebook = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
    before = _repo_outputs()
    began = time.perf_counter()
    NotebookClient(notebook, timeout=CELL_TIMEOUT, kernel_name="python3",
                   resources={"metadata": {"path": str(work)}}).execute()
    print(f"{name}: executed in {time.perf_counter() - began:.1f} s")
    created = _repo_outputs() - before
    assert not created, f"running {name} wrote into the repository: {sorted(created)}"
    return notebook


def _outputs(notebook):
    return [o for c in notebook.cells if c.cell_type == "code" for o in c.get("outputs", [])]


def _text(notebook):
    """Printed text and rendered Markdown of all outputs."""
    parts = []
    for out in _outputs(notebook):
        if out.output_type == "stream":
            parts.append(out.text)
        elif out.output_type in ("display_data", "execute_result"):
            parts.append(out.data.get("text/markdown", ""))
    return "\n".join(parts)


def _mime_count(notebook, mime):
    return sum(mime in out.get("data", {}) for out in _outputs(notebook))


def _check_common(notebook):
    errors = [o for o in _outputs(notebook) if o.output_type == "error"]
    assert not errors, f"cells errored: {[e.ename + ': ' + e.evalue for e in errors]}"
    assert _mime_count(notebook, "image/png") >= 1, "no inline figure"
    for cell in notebook.cells:
        if cell.cell_type == "code":
            assert "Traceback" not in "".join(o.get("text", "") for o in cell.outputs)


@pytest.mark.parametrize("name", NAMES)
def test_stored_without_outputs(name):
    notebook = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
    nbformat.validate(notebook)
    assert notebook.metadata["kernelspec"]["name"] == "python3"
    for cell in notebook.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, (
                f"{name} is stored with outputs; clear them before saving")


def test_quickstart(tmp_path, monkeypatch):
    notebook = _execute("01_quickstart", tmp_path, monkeypatch)
    _check_common(notebook)
    text = _text(notebook)
    assert re.search(r"base, 2D grid \(100, 100\): FAC = \d+ of 10000", text)
    assert re.search(r"4D grid \(100, 100, 100, 100\): FAC = \d+ of 100000000", text)
    assert re.search(r"normalised FAC = \d\.\d{3}", text)
    assert "| exact |" in text and "| closed-form |" in text
    assert "rank 5" in text and "load transfer" in text


def test_plan_and_compare(tmp_path, monkeypatch):
    notebook = _execute("02_plan_and_compare", tmp_path, monkeypatch)
    _check_common(notebook)
    assert _mime_count(notebook, "image/png") >= 4
    pages = [o.data["text/html"] for o in _outputs(notebook) if "text/html" in o.get("data", {})]
    assert any("<iframe srcdoc=" in page and "meshcat" in page.lower() for page in pages)
    text = _text(notebook)
    for metric in ("fac", "distance", "tipover"):
        assert re.search(rf"^\| {metric} \|", text, flags=re.M), f"no summary row {metric}"


def test_mobile_manipulator(tmp_path, monkeypatch):
    notebook = _execute("03_mobile_manipulator", tmp_path, monkeypatch)
    _check_common(notebook)
    assert _mime_count(notebook, "image/png") >= 4
    text = _text(notebook)
    assert "| only robot base |" in text and "| mobile manipulator |" in text
    assert ("first loses feasibility" in text) != ("NEVER loses feasibility" in text)
    assert "base alone on the same states" in text
