"""``stability_map_batch`` (over many states) builds the maps ``stability_map`` builds one by one.

Base, free arm and locked arm, both contact models, and cut-offs ``rcond`` that fall between
the singular values of different states (so the truncated pseudo-inverse keeps a different rank
from one state to the next within one batch).
"""

import dataclasses

import numpy as np
import pytest

from mm_fac.errors import InputError
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel
from mm_fac.stability.map import stability_map, stability_map_batch

RTOL = 1e-9

MODELS = [
    ContactModel("paper"),
    ContactModel("lateral"),
    ContactModel("paper", rcond=0.002),  # the 6th singular value is 1e-4 .. 7e-3 sigma_max
    # the lateral model's frames (t, n, l) are orthonormal: A A^T depends on the contact points
    # alone, its singular values barely change (5th and 6th 0.4065 sigma_max): a cut-off
    # above them drops both everywhere
    ContactModel("lateral", rcond=0.41),
]
SWITCHING = {0.002}


def _random_states(n_arm, n, seed):
    rng = np.random.default_rng(seed)
    return [State(*rng.uniform(-4, 4, 2), rng.uniform(-np.pi, np.pi), rng.uniform(-1.5, 1.5),
                  rng.uniform(-0.6, 0.6), arm_angles=rng.uniform(-1, 1, n_arm),
                  arm_rates=rng.uniform(-1, 1, n_arm)) for _ in range(n)]


def _leaves(obj, path=""):
    """(path, value) of every field of nested dataclasses (the robot and caches skipped)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        for f in dataclasses.fields(obj):
            if f.name not in ("robot", "_counts"):
                yield from _leaves(getattr(obj, f.name), f"{path}.{f.name}")
    else:
        yield path, obj


def _assert_same_map(expected, actual):
    pairs = list(zip(_leaves(expected), _leaves(actual), strict=True))
    assert len(pairs) > 30  # every field of every part, not an empty walk
    for (path, want), (path_got, got) in pairs:
        assert path == path_got
        if isinstance(want, np.ndarray | np.floating | float):
            want, got = np.asarray(want), np.asarray(got)
            assert got.shape == want.shape, path
            scale = float(np.max(np.abs(want))) if want.size else 0.0
            np.testing.assert_allclose(got, want, rtol=0, atol=RTOL * max(scale, 1e-12),
                                       err_msg=path)
        else:
            assert got == want, path
    assert actual.robot is expected.robot


@pytest.fixture(scope="module")
def robots(base_robot, arm_robot):
    return {"base": base_robot, "free arm": arm_robot, "locked arm": arm_robot.locked([0.0, 0.8])}


@pytest.mark.parametrize("model", MODELS, ids=lambda m: f"{m.name}-rcond{m.rcond:g}")
@pytest.mark.parametrize("which", ["base", "free arm", "locked arm"])
def test_batched_maps_equal_per_state_maps(robots, waves, which, model):
    robot = robots[which]
    states = _random_states(robot.n_arm, 12, seed=3)
    batch = stability_map_batch(robot, waves, states, model)
    assert len(batch) == len(states)
    ranks = set()
    for state, smap in zip(states, batch, strict=True):
        assert smap.state is state
        expected = stability_map(robot, waves, state, model)
        _assert_same_map(expected, smap)
        ranks.add(smap.forces.rank)
    if model.rcond in SWITCHING:
        assert len(ranks) >= 2, ranks  # the batch really mixes ranks


@pytest.mark.parametrize("which", ["base", "free arm"])
def test_batched_compliant_maps_equal_per_state_maps(robots, waves, which):
    """The same forces, the same friction facets (qhull may list them in another order when
    ``A`` differs in its last bit) and so the same count."""
    robot = robots[which]
    model = ContactModel("compliant", inverse="smooth")
    states = _random_states(robot.n_arm, 6, seed=3)
    for state, smap in zip(states, stability_map_batch(robot, waves, states, model),
                           strict=True):
        expected = stability_map(robot, waves, state, model)
        scale = 1.0 + np.abs(expected.forces.offset).max()
        np.testing.assert_allclose(smap.forces.offset, expected.forces.offset, rtol=0,
                                   atol=RTOL * scale)
        np.testing.assert_allclose(smap.forces.gain, expected.forces.gain, rtol=0,
                                   atol=RTOL * (1.0 + np.abs(expected.forces.gain).max()))
        got = np.column_stack([smap.G, smap.h])
        want = np.column_stack([expected.G, expected.h])
        assert got.shape == want.shape
        distance = np.abs(got[:, None, :] - want[None, :, :]).max(axis=2)
        assert distance.min(axis=1).max() < 1e-7 * (1.0 + np.abs(want).max())
        assert smap.fac() == expected.fac()


def test_batched_maps_of_no_states_and_wrong_arm(base_robot, arm_robot, waves):
    model = ContactModel()
    assert stability_map_batch(base_robot, waves, [], model) == []
    arm_state = _random_states(2, 1, seed=0)[0]
    with pytest.raises(InputError, match="arm joints"):
        stability_map_batch(base_robot, waves, [arm_state], model)
    assert stability_map_batch(arm_robot, waves, [arm_state], model)[0].n_controls == 4
