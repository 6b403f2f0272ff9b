"""mm_fac.conventions: one definition of the shared constants, and nothing cites a missing file."""

import pathlib

import numpy as np
import pytest

from mm_fac import conventions
from mm_fac.fac import AccelerationGrid
from mm_fac.physics import contact, dynamics

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_constants_have_the_documented_values():
    np.testing.assert_array_equal(conventions.GRAVITY, [0.0, 0.0, -9.81])
    assert conventions.WHEEL_NAMES == ("front_left", "rear_left", "rear_right", "front_right")
    assert conventions.DEFAULT_RHO == 0.7
    assert conventions.DEFAULT_RCOND == 1e-2
    assert conventions.GRID_POINTS == 100
    assert conventions.VDOT_BOUNDS == (-5.0, 5.0)
    assert conventions.HEADING_ACCEL_BOUNDS == (-20.0, 20.0)
    assert conventions.ARM_ACCEL_BOUNDS == (-20.0, 20.0)
    with pytest.raises(ValueError):
        conventions.GRAVITY[2] = 0.0  # read-only: no caller can change gravity for all


def test_old_names_are_the_same_objects():
    assert dynamics.GRAVITY is conventions.GRAVITY
    assert contact.DEFAULT_RHO is conventions.DEFAULT_RHO
    assert contact.DEFAULT_RCOND is conventions.DEFAULT_RCOND


def test_grid_defaults_come_from_the_conventions():
    base = AccelerationGrid.base()
    assert base.points == (conventions.GRID_POINTS,) * 2
    assert tuple(base.lower) == (conventions.VDOT_BOUNDS[0], conventions.HEADING_ACCEL_BOUNDS[0])
    assert tuple(base.upper) == (conventions.VDOT_BOUNDS[1], conventions.HEADING_ACCEL_BOUNDS[1])
    arm = AccelerationGrid.with_arm(n_arm=2)
    assert tuple(arm.lower[2:]) == (conventions.ARM_ACCEL_BOUNDS[0],) * 2
    assert tuple(arm.upper[2:]) == (conventions.ARM_ACCEL_BOUNDS[1],) * 2


def test_docstring_states_the_conventions_and_the_errata():
    doc = conventions.__doc__
    for needle in ("Rz(heading) @ Ry(pitch) @ Rx(roll)", "front-left", "rho", "rcond",
                   "linspace", "Errata", "Eq. 14", "Eq. 17", "Eq. 28", "Notes on the paper's model",
                   "m/s^2", "rad/s^2"):
        assert needle in doc, needle


def test_nothing_cites_a_design_file_that_users_do_not_have():
    missing = "DESIGN" + ".md"  # spelled apart so that this file does not match itself
    offenders = []
    for folder in ("mm_fac", "planners", "tests", "notebooks", "urdf"):
        for path in sorted((ROOT / folder).rglob("*")):
            if path.suffix in {".py", ".ipynb", ".md", ".urdf", ".toml"} and path.is_file():
                if missing in path.read_text(encoding="utf-8"):
                    offenders.append(str(path.relative_to(ROOT)))
    if missing in (ROOT / "README.md").read_text(encoding="utf-8"):
        offenders.append("README.md")
    assert offenders == []
