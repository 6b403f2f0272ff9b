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
    assert commands[0].startswith("pip install . && mm-fac ")
    assert "pytest" in commands[1]


def test_ci_runs_the_readme_test_command():
    test_command = _blocks("bash")[0].strip().splitlines()[1]
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert test_command in ci


def test_python_example_runs(capsys):
    example = _blocks("python")[0]
    exec(compile(example, "README.md", "exec"), {})
    out = capsys.readouterr().out
    assert "largest wheel gap" in out and "paper" in out
