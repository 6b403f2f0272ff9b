"""The smooth inverse of A: the truncated one away from the cut-off, continuous across it."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mm_fac.errors import InputError
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel, smooth_pinv_batch, truncated_pinv_batch
from mm_fac.robot.model import load_robot
from mm_fac.stability.map import stability_map
from mm_fac.world.terrain import Plane, Sinusoid

SMOOTH = ContactModel("paper", inverse="smooth")


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_equal_to_the_truncated_inverse_away_from_the_cut_off(seed):
    rng = np.random.default_rng(seed)
    u, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    v, _ = np.linalg.qr(rng.normal(size=(8, 8)))
    sigma = np.sort(rng.uniform(0.05, 1.0, 6))[::-1]
    sigma[-1] = rng.choice([0.004, 0.03]) * sigma[0]  # below the cut-off, or above twice it
    matrix = (u * sigma) @ v[:6]
    smooth, _, _ = smooth_pinv_batch(matrix[None], 0.01)
    truncated, _, _ = truncated_pinv_batch(matrix[None], 0.01)
    np.testing.assert_allclose(smooth, truncated, atol=1e-12 * np.abs(truncated).max())


def test_continuous_across_the_cut_off():
    """sigma_min / sigma_max swept across rcond: the smooth inverse moves by at most its
    largest gain times the step, the truncated one jumps by 1 / sigma_min."""
    rng = np.random.default_rng(1)
    u, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    v, _ = np.linalg.qr(rng.normal(size=(8, 8)))
    ratios = np.linspace(0.009, 0.011, 201)
    stack = []
    for ratio in ratios:
        sigma = np.array([1.0, 0.8, 0.6, 0.4, 0.2, ratio])
        stack.append((u * sigma) @ v[:6])
    smooth = smooth_pinv_batch(np.array(stack), 0.01)[0]
    truncated = truncated_pinv_batch(np.array(stack), 0.01)[0]
    smooth_steps = np.abs(np.diff(smooth, axis=0)).max()
    truncated_steps = np.abs(np.diff(truncated, axis=0)).max()
    assert truncated_steps > 20  # up to 1 / 0.01 (times singular-vector entries): the switch
    assert smooth_steps < 1.0  # the weight rises from 0 at the cut-off


def test_forces_along_a_fine_heading_sweep_across_a_rank_switch():
    base = load_robot("paper").without_arm()
    terrain = Sinusoid(A=0.7, a=0.5, B=0.7, b=0.5)
    line = [State(-1.4, 5.0, math.radians(h)) for h in np.linspace(-22.0, -24.0, 41)]
    smooth = [stability_map(base, terrain, s, SMOOTH) for s in line]
    truncated = [stability_map(base, terrain, s, "paper") for s in line]
    u0 = np.zeros(2)
    ranks = {m.forces.rank for m in truncated}
    assert ranks == {5, 6}  # the truncated inverse switches rank on this line
    jump = max(np.abs(a.forces.forces(u0) - b.forces.forces(u0)).max()
               for a, b in zip(truncated, truncated[1:], strict=False))
    step = max(np.abs(a.forces.forces(u0) - b.forces.forces(u0)).max()
               for a, b in zip(smooth, smooth[1:], strict=False))
    assert jump > 100.0  # [N] between neighbours 0.05 deg apart
    assert step < 1.0  # [N]


def test_smooth_inverse_on_flat_ground_and_its_settings():
    base = load_robot("paper").without_arm()
    rest = State(0.0, 0.0, 0.0)
    assert stability_map(base, Plane(0.0), rest, SMOOTH).fac() == stability_map(
        base, Plane(0.0), rest, "paper").fac() == 3408
    assert ContactModel.from_dict(SMOOTH.as_dict()) == SMOOTH
    with pytest.raises(InputError, match="exactly the keys"):
        ContactModel.from_dict({"name": "paper"})  # no default filled in for a missing key
    with pytest.raises(InputError, match="inverse must be one of"):
        ContactModel("paper", inverse="exact")
    with pytest.raises(InputError, match="needs rcond > 0"):
        ContactModel("paper", rcond=0.0, inverse="smooth")


def test_mm_fac_fac_takes_the_inverse(capsys):
    import json

    from planners.cli import main

    state = ["--terrain", "sinusoid:A=0.7,a=0.5,B=0.7,b=0.5", "--pose", "-1.4,5,-35",
             "--arm", "none", "--contact-model", "paper", "--json"]
    counts = {}
    for inverse in ("truncated", "smooth"):
        assert main(["fac", *state, "--inverse", inverse]) == 0
        payload = json.loads(capsys.readouterr().out)
        assert payload["inverse"] == inverse
        counts[inverse] = payload["count"]
    assert counts["truncated"] == 0 < counts["smooth"]  # rank 6 just above the cut-off
