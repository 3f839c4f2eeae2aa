"""Behaviour cloning from the MPC expert (``cablesim.envs.cloning``): a clone fitted on a few
expert rollouts is nearer the expert's return than a random policy is, the DAgger and noise
settings do what they say, and bad settings raise the typed error."""

import numpy as np
import pytest

pytest.importorskip("gymnasium", reason="the gym extra is not installed (pip install '.[gym]')")
pytest.importorskip("sklearn")

from cablesim.envs.cloning import clone, demonstrations, evaluate  # noqa: E402
from cablesim.errors import SettingsError  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")  # tiny fits
CABLE = "cablesim/CableRobot-v0"
SHORT = {"duration": 0.6}


def mean_return(policy, seeds=(50, 51)):
    return float(np.mean([r["return"] for r in evaluate(CABLE, policy, seeds, **SHORT)]))


def test_a_clone_of_a_few_rollouts_is_nearer_the_expert_than_random_is():
    policy, report = clone(
        CABLE, "iol-lmpc", [0, 1], noise=0.05, solver="adam", hidden=(64, 64), max_iter=200, **SHORT
    )
    assert report.samples == [2 * 60]
    expert, cloned, random = mean_return("iol-lmpc"), mean_return(policy), mean_return(None)
    assert abs(cloned - expert) < abs(random - expert), (expert, cloned, random)


def test_demonstrations_label_the_experts_actions_and_noise_moves_the_states():
    plain = demonstrations(CABLE, "iol-lmpc", [3], duration=0.2)
    again = demonstrations(CABLE, "iol-lmpc", [3], duration=0.2)
    noisy = demonstrations(CABLE, "iol-lmpc", [3], noise=0.05, duration=0.2)
    assert plain.observations.shape == (20, 36) and plain.actions.shape == (20, 6)
    np.testing.assert_array_equal(plain.observations, again.observations)  # deterministic
    assert np.all(np.abs(plain.actions) <= 1.0)
    np.testing.assert_array_equal(plain.observations[0], noisy.observations[0])  # the same start
    assert not np.allclose(plain.observations[5:], noisy.observations[5:])  # then driven apart


def test_dagger_adds_the_experts_labels_of_the_clones_states():
    _, report = clone(
        CABLE, "iol-lmpc", [0], dagger_rounds=1, solver="adam", hidden=(16,), max_iter=20, duration=0.2
    )
    assert report.samples[0] == 20 and 20 < report.samples[1] <= 40  # the clone may leave the box early


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"noise": -0.1}, "noise must be finite"),
        ({"solver": "sgd"}, "solver must be"),
        ({"dagger_rounds": -1}, "dagger"),
    ],
)
def test_bad_settings_raise_the_typed_error(kwargs, message):
    with pytest.raises(SettingsError, match=message):
        clone(CABLE, "iol-lmpc", [0], duration=0.05, **kwargs)
