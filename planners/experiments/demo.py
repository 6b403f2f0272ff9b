"""``mm-fac demo``: the mobile manipulators end to end, figures and a 3D page.

For each demo scenario, the paper's mobile manipulator and a Husky carrying a UR5 on the same
terrain: plans the robot from its initial arm configurations and its base alone, evaluates the
base alone and the locked arms along the free-arm trajectory (Fig. 14), Table 3, and writes
the figures, the summary tables and the trajectories, the first scenario's into the output
folder, each other one's into a sub-folder named after it; one static meshcat page shows every
trajectory of every robot.
"""

from __future__ import annotations

import pathlib
import time
from collections.abc import Sequence

from planners.experiments.comparison import Comparison, compare
from planners.experiments.scenario import Scenario, load_scenario

DEMO_SCENARIOS = ("mobile_manipulator", "husky_ur5")
"""The demo's scenarios: the paper's robot and the Husky + UR5, on the same sinusoid."""
DEMO_DIR = "mm-fac-demo"


def run_demo(out_dir: str | pathlib.Path = DEMO_DIR, quiet: bool = False,
             overwrite: bool = True, html: bool = True,
             scenarios: Sequence[Scenario] | None = None) -> tuple[Comparison, float]:
    """Run the demo into ``out_dir``; returns the comparisons together and the wall time [s].

    ``scenarios`` defaults to the shipped :data:`DEMO_SCENARIOS`. In the result every row
    names its ``scenario``; the trajectories of the second and later scenarios are labelled
    ``"<scenario>: <label>"``; ``extras`` maps each scenario's name to its comparison's.
    """
    began = time.perf_counter()
    scenarios = ([load_scenario(name) for name in DEMO_SCENARIOS] if scenarios is None
                 else list(scenarios))
    out = pathlib.Path(out_dir)
    result = Comparison()
    for k, scenario in enumerate(scenarios):
        folder = out if k == 0 else out / scenario.name
        comparison = compare(scenario, folder, quiet=quiet, overwrite=overwrite, locked=True,
                             runs=("free", "none"))
        prefix = "" if k == 0 else f"{scenario.name}: "
        result.rows.extend({"scenario": scenario.name, **row} for row in comparison.rows)
        result.trajectories.update({prefix + label: trajectory for label, trajectory
                                    in comparison.trajectories.items()})
        result.files.extend(comparison.files)
        result.extras[scenario.name] = comparison.extras
    if html:
        from mm_fac.viz.meshcat.view import write_static_html

        page = out / "view.html"
        labels = list(result.trajectories)
        write_static_html([result.trajectories[k] for k in labels], page,
                          names=[k.replace(": ", "_").replace(" ", "_") for k in labels],
                          overwrite=overwrite, color_by="fac")
        result.files.append(page)
    return result, time.perf_counter() - began
