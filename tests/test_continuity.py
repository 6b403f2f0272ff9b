"""The default contact model is continuous: forces along fine lines, re-timing planned paths."""

from __future__ import annotations

import numpy as np
import pytest

import planners
from mm_fac import timescaling
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel
from mm_fac.robot.model import load_robot
from planners.tools.model_survey import TERRAINS, line_states, max_force_step
from planners.tools.retime_survey import PAIRS

ISSUE_SINUSOIDS = ("rough_1", "rough_2", "rough_3", "gentle")
STEP_BOUND = 0.05
"""Largest change of a wheel force between states 1 mm apart [N] (measured: 0.012 N at most,
``python -m planners.tools.model_survey``; the paper model's rank switch jumps by hundreds)."""


@pytest.mark.parametrize("name", ISSUE_SINUSOIDS)
def test_default_forces_change_little_between_states_1_mm_apart(name):
    assert ContactModel().name == "compliant"
    line = line_states(spacing=1e-3, length=0.5)
    assert max_force_step(TERRAINS[name], ContactModel(), line) < STEP_BOUND
    assert max_force_step(TERRAINS[name], ContactModel("lateral"), line) < STEP_BOUND


def test_the_paper_model_jumps_on_the_same_kind_of_line():
    """The contrast: on the default study's terrain the truncated inverse switches rank."""
    from mm_fac.world.terrain import Sinusoid

    line = [State(-1.4, 5.0, np.radians(h)) for h in np.linspace(-22.0, -24.0, 41)]
    terrain = Sinusoid(0.7, 0.5, 0.7, 0.5)
    assert max_force_step(terrain, ContactModel("paper"), line) > 100.0
    assert max_force_step(terrain, ContactModel("paper", inverse="smooth"), line) < 1.0
    assert max_force_step(terrain, ContactModel(), line) < STEP_BOUND
    assert max_force_step(terrain, ContactModel("compliant"), line) < STEP_BOUND


@pytest.mark.parametrize("name", ["gentle"])
def test_paths_planned_with_the_default_model_retime_with_casadi_and_toppra(name):
    start, far = PAIRS[name]
    goal = ((start[0] + far[0]) / 2, (start[1] + far[1]) / 2)  # half the way: the suite's time
    config = planners.PlannerConfig(first_solution=True, time_limit=600.0)  # a safety net
    base = load_robot("paper").without_arm()
    planned = planners.plan(base, TERRAINS[name], State(*start), goal, config)
    assert planned.status == "reached"
    result = timescaling.retime(planned, start="rest", end="auto", check="toppra")
    assert result.solution.duration == pytest.approx(result.toppra.duration, rel=0.01)
    assert result.solution.duration < planned.duration
