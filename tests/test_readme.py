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


def _commands():
    from planners.cli import build_parser

    return build_parser()._subparsers._group_actions[0].choices


def test_every_command_in_the_table_exists():
    names = set(re.findall(r"^\| `mm-fac ([a-z-]+)", README, flags=re.M))
    assert names == set(_commands())


def _option_table():
    """The README's option table: option -> the commands it names."""
    section = README[README.index("| option | commands | value [unit] |"):]
    rows = {}
    for line in section.splitlines()[2:]:
        if not line.startswith("| `--"):
            break
        option, commands = re.match(r"\| `(--[a-z-]+)` \| ([^|]+) \|", line).groups()
        assert option not in rows, f"{option} has two rows"
        rows[option] = {c.strip() for c in commands.split(",")}
    return rows


def test_the_option_table_names_every_option_with_the_commands_that_take_it():
    """Walks the real parser: each sub-command's option strings, and the table's rows."""
    taken = {}
    for name, command in _commands().items():
        for action in command._actions:
            for option in action.option_strings:
                if option not in ("-h", "--help"):
                    taken.setdefault(option, set()).add(name)
    table = _option_table()
    assert sorted(set(taken) - set(table)) == [], "options missing from the README's table"
    assert sorted(set(table) - set(taken)) == [], "the README's table names unknown options"
    wrong = {option: (table[option], commands) for option, commands in taken.items()
             if table[option] != commands}
    assert wrong == {}, "table commands != the parser's (table, parser)"


def test_the_option_table_is_read_as_written():
    """The reader of the test above sees the table's rows (not an empty section)."""
    table = _option_table()
    assert table["--pose"] == {"posture", "forces", "fac"} and len(table) > 50
