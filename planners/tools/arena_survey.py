"""A study's ``benchmark.db``, as its readers see it: ``python -m planners.tools.arena_survey``.

``DIR [--out FOLDER] [--json]``. ``DIR`` is a study's results folder (``mm-fac study ... --out
DIR``) or a ``benchmark.db`` itself.

1. **sqlite3** (Python's own): every table with its row count and columns
   (:func:`planners.studies.arena.read_benchmark_db`), the experiments and planner
   configurations, and per experiment and configuration the runs, the solved share and the
   median ``time`` [s].
2. **Planner Arena-style page** from the file alone: ``FOLDER/arena.png``
   (:func:`planners.studies.arena.plot_arena`; default ``FOLDER``: ``DIR``).
3. **Planner Arena itself**, where ``plannerarena`` is installed (the ``[arena]`` extra): its
   loader ``plannerarena.database.load_database`` on the file (the shapes it reads: runs,
   attributes, problem parameters, progress rows) and its own plots of the first
   experiment, ``performance.boxplot`` of ``time`` and ``performance.enums_plot`` of
   ``status`` (their x labels slanted), as ``FOLDER/plannerarena_time.png`` and
   ``FOLDER/plannerarena_status.png``.

Not a test: it reads whatever study you point it at.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import statistics
from collections.abc import Sequence
from typing import Any

from mm_fac.errors import InputError
from planners.studies.arena import describe, plot_arena, read_benchmark_db


def _database_path(target: str) -> pathlib.Path:
    path = pathlib.Path(target)
    return path / "benchmark.db" if path.is_dir() else path


def per_configuration(database: Any) -> list[dict[str, Any]]:
    """Per experiment and planner configuration: runs, solved, median time [s]."""
    out = []
    for experiment in database.experiments:
        runs = [r for r in database.runs if r["experimentid"] == experiment["id"]]
        for planner in dict.fromkeys(r["planner"] for r in runs):
            mine = [r for r in runs if r["planner"] == planner]
            times = [r["time"] for r in mine if r["time"] is not None]
            out.append({"experiment": experiment["name"], "planner": planner,
                        "runs": len(mine), "solved": sum(bool(r["solved"]) for r in mine),
                        "median_time": statistics.median(times) if times else None})
    return out


def planner_arena(path: pathlib.Path, folder: pathlib.Path) -> dict[str, Any] | None:
    """Planner Arena's own reading and plots of ``path`` (None without ``plannerarena``)."""
    try:
        import plotnine as p9
        import polars as pl
        from plannerarena import database, performance
    except ImportError:
        return None
    data = database.load_database(path)
    first = data["problem_names"][0]
    runs = data["runs"].filter(pl.col("experiment") == first)
    enums = data["enums"].filter(pl.col("name") == "status")
    files = {"time": folder / "plannerarena_time.png",
             "status": folder / "plannerarena_status.png"}
    slanted = p9.theme(axis_text_x=p9.element_text(rotation=40, ha="right"))
    (performance.boxplot(runs, "time", "", "o", True) + slanted).save(
        files["time"], verbose=False, width=9, height=5, dpi=120)
    (performance.enums_plot(runs, enums, "") + slanted).save(
        files["status"], verbose=False, width=9, height=5, dpi=120)
    return {"runs": data["runs"].height, "attributes": list(data["attributes"]),
            "parameters": list(data["parameters"]), "problems": list(data["problem_names"]),
            "planner_configs": data["planner_configs"].height,
            "progress_rows": data["progress"].height, "plotted_problem": first,
            "files": {k: str(v) for k, v in files.items()}}


def main(argv: Sequence[str] | None = None) -> int:
    """Print what each reader finds in the database; write the plots."""
    parser = argparse.ArgumentParser(prog="python -m planners.tools.arena_survey",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("target", metavar="DIR", help="a study's results folder or a .db file")
    parser.add_argument("--out", help="folder for the plots (default: DIR's folder)")
    parser.add_argument("--json", action="store_true", help="one JSON object")
    args = parser.parse_args(argv)
    path = _database_path(args.target)
    try:
        database = read_benchmark_db(path)
    except InputError as error:
        parser.exit(2, f"{parser.prog}: error: {error}\n")
    folder = pathlib.Path(args.out) if args.out else path.parent
    folder.mkdir(parents=True, exist_ok=True)
    plot_arena(database, folder / "arena.png")
    report = {**describe(database), "per_configuration": per_configuration(database),
              "arena_png": str(folder / "arena.png"),
              "plannerarena": planner_arena(path, folder)}
    if args.json:
        print(json.dumps(report, indent=1))
        return 0
    print(f"{path}: opened with sqlite3")
    for table, entry in report["tables"].items():
        print(f"  {table:<16}{entry['rows']:>7} rows  {', '.join(entry['columns'])}")
    print(f"{len(report['experiments'])} experiments, planner configurations: "
          f"{', '.join(report['planner_configs'])}")
    for row in report["per_configuration"]:
        median = "-" if row["median_time"] is None else f"{row['median_time']:.2f} s"
        print(f"  {row['experiment']} | {row['planner']}: {row['solved']}/{row['runs']} solved, "
              f"median time {median}")
    print(f"wrote {report['arena_png']}")
    arena = report["plannerarena"]
    if arena is None:
        print("plannerarena is not installed (pip install 'mm_fac[arena]'): its check skipped")
    else:
        print(f"plannerarena.database.load_database: {arena['runs']} runs over "
              f"{len(arena['problems'])} problems, {arena['planner_configs']} planner configs, "
              f"{arena['progress_rows']} progress rows; parameters "
              f"{', '.join(arena['parameters'])}; {len(arena['attributes'])} attributes")
        print(f"wrote {', '.join(arena['files'].values())} (Planner Arena's own plots of "
              f"{arena['plotted_problem']})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
