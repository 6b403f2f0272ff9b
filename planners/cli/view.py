"""The ``mm-fac view`` sub-command: trajectories in the browser (meshcat).

``mm-fac view RUN.npz [RUN2.npz ...]`` (or one mission folder, ``mm-fac run --out DIR``:
:mod:`planners.missions.view`) serves the scene on 127.0.0.1 until Ctrl-C;
``--out PAGE.html`` writes a self-contained static page instead (an existing one is refused
without ``--overwrite``). The viewer is imported only when the command runs, so the rest of
the CLI starts without meshcat.
"""

from __future__ import annotations

import argparse
import pathlib
from typing import Any

from planners.cli.options import add_out, check_out_file, names, positive_float

__all__ = ["register"]


def _size(n_bytes: int) -> str:
    return f"{n_bytes / 1e6:.2f} MB" if n_bytes >= 1e5 else f"{n_bytes / 1e3:.1f} kB"


def _cmd_view(args: argparse.Namespace) -> int:
    from mm_fac.errors import InputError
    from mm_fac.viz.meshcat import view

    if args.names is not None and len(args.names) != len(args.runs):
        raise InputError(f"--names has {len(args.names)} names for {len(args.runs)} "
                         "trajectory files")
    options = {"names": args.names, "color_by": args.color_by, "forces": args.forces,
               "fps": args.fps, "resolution": args.resolution}
    if len(args.runs) == 1 and pathlib.Path(args.runs[0], "mission.json").is_file():
        return _view_mission(args)
    if args.out is not None:
        check_out_file(args.out, args.overwrite, (".html", ".htm"))
        path = view.write_static_html(args.runs, args.out, overwrite=args.overwrite, **options)
        print(f"wrote {path} ({_size(path.stat().st_size)})")
        return 0
    if args.overwrite:
        raise InputError("--overwrite replaces the page --out writes; give --out PAGE.html")
    view.build_scene(args.runs, **options).serve()
    return 0


def _view_mission(args: argparse.Namespace) -> int:
    """A mission folder (``mm-fac run --out DIR``): :func:`planners.missions.view.mission_scene`."""
    from mm_fac.errors import InputError
    from mm_fac.files import write_text_atomic
    from planners.missions.view import mission_scene

    if args.names is not None or args.forces:
        raise InputError("--names and --forces are for trajectory files, not a mission folder")
    scene = mission_scene(args.runs[0], color_by=args.color_by, fps=args.fps,
                          resolution=args.resolution)
    if args.out is not None:
        target = check_out_file(args.out, args.overwrite, (".html", ".htm"))
        path = write_text_atomic(target, scene.to_html())
        print(f"wrote {path} ({_size(path.stat().st_size)})")
        return 0
    if args.overwrite:
        raise InputError("--overwrite replaces the page --out writes; give --out PAGE.html")
    scene.serve()
    return 0


def register(commands: Any) -> argparse.ArgumentParser:
    """Add the ``view`` sub-command to ``commands`` (an argparse sub-parsers object)."""
    parser = commands.add_parser(
        "view", help="show trajectories in the browser (meshcat): terrain, robot, FAC path",
        description="Animate saved trajectories on their terrain. Without --out, serve on "
                    "127.0.0.1 and print the URL (Ctrl-C stops); with --out, write a "
                    "self-contained static page.")
    parser.add_argument("runs", nargs="+", metavar="RUN.npz",
                        help="trajectory files (same terrain), shown side by side; or one "
                             "mission folder (mm-fac run --out DIR): the map appearing, each "
                             "plan at its time, the executed path")
    add_out(parser, "write this static page (.html) instead of serving", "PAGE.html",
            required=False)
    parser.add_argument("--color-by", choices=("height", "fac"), default="height",
                        help="terrain colours: height, or normalised FAC near the paths "
                             "(default: %(default)s)")
    parser.add_argument("--forces", action="store_true",
                        help="draw the wheel normal forces N_i along the terrain normal")
    parser.add_argument("--names", type=names("--names"), default=None, metavar="A,B,...",
                        help="scene names, one per file (default: planner and arm mode "
                             "from the metadata)")
    parser.add_argument("--fps", type=positive_float("--fps"), default=25.0,
                        help="animation frame rate [1/s] (default: %(default)s)")
    parser.add_argument("--resolution", type=positive_float("--resolution"), default=None,
                        metavar="M", help="terrain mesh cell size [m] (default: extent / 100)")
    parser.set_defaults(run=_cmd_view)
    return parser
