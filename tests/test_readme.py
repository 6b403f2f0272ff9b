"""The README cannot drift: its example runs, and CI runs its test command."""

import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _blocks(language):
    return re.findall(rf"```{language}\n(.*?)```", README, flags=re.S)


def test_first_lines_are_the_two_commands():
    commands = _blocks("bash")[0].strip().splitlines()
    assert len(commands) == 2
    assert commands[0] == "pip install . && mm-fac demo"
    assert "pytest" in commands[1]


def test_ci_runs_the_readme_commands_in_order():
    """Both README lines, verbatim, each on its own line of ``.ci/run``, the first one first."""
    first, second = _blocks("bash")[0].strip().splitlines()
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert first in ci and second in ci
    assert ci.index(first) < ci.index(second)


def test_demo_folder_is_ignored():
    """``mm-fac demo`` writes into ``mm-fac-demo/`` of the working folder (CI: the checkout)."""
    from planners.experiments.demo import DEMO_DIR

    assert f"{DEMO_DIR}/" in (ROOT / ".gitignore").read_text().splitlines()


def test_python_example_runs(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    example = _blocks("python")[0]
    exec(compile(example, "README.md", "exec"), {})
    out = capsys.readouterr().out
    assert "FAC = " in out and "feasible: True" in out and "steps," in out
    assert (tmp_path / "run.npz").is_file()


def test_every_command_in_the_table_exists():
    from planners.cli.planning_commands import register
    from planners.cli.state_commands import build_parser

    names = set(re.findall(r"^\| `mm-fac ([a-z-]+)", README, flags=re.M))
    # the mm-fac console script (planners.cli.planning_commands.main): mm_fac's commands and the planners'
    commands = build_parser(extensions=(register,))._subparsers._group_actions[0].choices
    assert names == set(commands)
