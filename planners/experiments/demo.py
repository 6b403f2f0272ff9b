"""``mm-fac demo``: the mobile-manipulator scenario end to end, figures and a 3D page.

Plans the paper's mobile manipulator from both initial arm configurations and the base
alone, evaluates the base alone and locked arms along the free-arm trajectory (Fig. 14),
Table 3, writes the figures, the summary tables, the trajectories and a static meshcat page
into one folder.
"""

from __future__ import annotations

import pathlib
import time

from planners.experiments.comparison import Comparison, compare
from planners.experiments.scenario import Scenario, load_scenario

DEMO_SCENARIO = "mobile_manipulator"
DEMO_DIR = "mm-fac-demo"


def run_demo(out_dir: str | pathlib.Path = DEMO_DIR, quiet: bool = False,
             overwrite: bool = True, html: bool = True,
             scenario: Scenario | None = None) -> tuple[Comparison, float]:
    """Run the demo into ``out_dir``; returns the comparison and the wall time [s].

    ``scenario`` defaults to the shipped ``mobile_manipulator`` (the lateral model).
    """
    began = time.perf_counter()
    scenario = scenario or load_scenario(DEMO_SCENARIO)
    out = pathlib.Path(out_dir)
    comparison = compare(scenario, out, quiet=quiet, overwrite=overwrite, locked=True,
                         runs=("free", "none"))
    if html:
        from mm_fac.viz.meshcat.view import write_static_html

        page = out / "view.html"
        labels = list(comparison.trajectories)
        write_static_html([comparison.trajectories[k] for k in labels], page,
                          names=[k.replace(" ", "_") for k in labels], overwrite=overwrite,
                          color_by="fac")
        comparison.files.append(page)
    return comparison, time.perf_counter() - began
