"""``mm-fac simulate``: execute a planned trajectory in MuJoCo and say whether it held.

Writes ``--out SIM.npz`` (:class:`mm_fac.sim.SimResult`; an existing file is refused without
``--overwrite``). ``--json`` prints one object with the keys ``status``, ``message``,
``duration`` [s], ``max_tracking_error`` [m], ``lift_off_seconds`` (per wheel, s),
``min_normal`` (per wheel, filtered, N), ``max_friction_use`` (tangential over rho times
normal), ``slide_seconds`` (per wheel, s), ``excess_slide_seconds`` (per wheel: sliding
beyond the scrub of a turn, s), ``steps``, ``max_slip`` [m/s], ``wheels``,
``normal_rms_error`` (per contact model, N: predicted at the simulated states against
simulated), ``seconds`` (wall) and ``out``. Needs the ``[sim]`` extra (MuJoCo).
"""

from __future__ import annotations

import argparse

from mm_fac.conventions import CONTACT_MODELS
from mm_fac.errors import InputError
from planners.cli.options import (
    add_json,
    add_out,
    add_quiet,
    check_out_file,
    positive_float,
    print_json,
)


def register(commands: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``simulate`` sub-command to ``commands`` (an argparse sub-parsers object)."""
    parser = commands.add_parser(
        "simulate", help="execute a trajectory in MuJoCo: lift-off, slip, tip-over, tracking")
    parser.add_argument("run_file", metavar="RUN.npz", help="planned trajectory file")
    add_out(parser, "the simulation file (.npz)", "SIM.npz")
    parser.add_argument("--timestep", type=positive_float("--timestep"), default=0.002,
                        metavar="S", help="MuJoCo's time step [s] (default: %(default)s)")
    parser.add_argument("--models", default=",".join(CONTACT_MODELS), metavar="M1,M2",
                        help="contact models whose normal forces are compared with the "
                             "simulated ones, comma-separated, or none (default: "
                             "%(default)s)")
    add_quiet(parser)
    add_json(parser)
    parser.set_defaults(run=_cmd_simulate)
    return parser


def _models(text: str) -> tuple[str, ...]:
    if text.strip().lower() == "none":
        return ()
    names = tuple(name.strip() for name in text.split(",") if name.strip())
    unknown = [name for name in names if name not in CONTACT_MODELS]
    if unknown:
        raise InputError(f"--models: unknown contact model(s) {unknown}; known: "
                         f"{list(CONTACT_MODELS)} or none")
    return names


def _cmd_simulate(args: argparse.Namespace) -> int:
    from mm_fac.sim import SimSettings, simulate
    from mm_fac.trajectory import Trajectory

    out = check_out_file(args.out, args.overwrite, (".npz",))
    models = _models(args.models)
    planned = Trajectory.load(args.run_file)
    rho = planned.info.contact.rho
    settings = SimSettings(timestep=args.timestep, rho=rho)
    bar, progress = None, None
    if not (args.quiet or args.json):
        from tqdm import tqdm

        bar = tqdm(total=100, desc="simulate", unit="%", leave=False)

        def progress(fraction: float) -> None:
            bar.update(int(100 * fraction) - bar.n)

    try:
        result = simulate(planned, settings=settings, contact_models=models,
                          progress=progress)
    finally:
        if bar is not None:
            bar.close()
    result.save(out, overwrite=args.overwrite)
    payload = {**result.summary_dict(), "out": str(out)}
    if args.json:
        print_json(payload)
        return 0
    summary = result.summary
    print(f"status     {result.status}: {result.message}")
    print(f"executed   {summary['duration']:.2f} s, tracking error up to "
          f"{summary['max_tracking_error']:.3f} m, slip up to {summary['max_slip']:.3f} m/s")
    for name, lift, low, slide in zip(summary["wheels"], summary["lift_off_seconds"],
                                      summary["min_normal"], summary["slide_seconds"],
                                      strict=True):
        print(f"wheel      {name}: least normal {low:.1f} N, off the ground {lift:.2f} s, "
              f"sliding {slide:.2f} s")
    print(f"friction   up to {summary['max_friction_use']:.2f} of rho N")
    for name, error in summary["normal_rms_error"].items():
        shown = "n/a" if error is None else f"{error:.2f} N"
        print(f"model      {name}: normal forces off by {shown} (RMS)")
    print(f"written    {out} ({summary['seconds']:.1f} s)")
    return 0
