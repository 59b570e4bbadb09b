import numpy as np
import pytest

from topoeval.errors import InputError, TopoevalError
from topoeval.sim import NOISE, get_noise_model, integrate_odometry, list_noise_models
from topoeval.sim.odometry import chain_increments, local_increments


def _straight(n=151, rate=15.0, speed=1.0):
    t = np.arange(n) / rate
    return t, np.column_stack([speed * t, np.zeros(n), np.zeros(n)])


def test_presets():
    assert {"paper", "white", "none"} <= set(list_noise_models())
    paper = get_noise_model("paper")
    assert (paper.sigma_v, paper.sigma_w, paper.hold_s) == (0.0075, 0.015, 10.0)
    assert get_noise_model("white").hold_s == 0.0
    assert get_noise_model("paper", sigma_w=0.1).sigma_w == 0.1
    with pytest.raises(TopoevalError, match="sigma_v"):
        get_noise_model("paper", sigma_v=-1.0)
    with pytest.raises(TopoevalError, match="no option"):
        get_noise_model("none", sigma_v=1.0)
    assert NOISE.parse_options("paper", ["hold_s=5", "moving_only=yes"]) == {"hold_s": 5.0, "moving_only": True}


def test_increments_round_trip():
    rng = np.random.default_rng(1)
    p = np.cumsum(rng.normal(size=(50, 3)) * [0.1, 0.1, 0.2], axis=0)
    q = chain_increments(p[0], local_increments(p))
    np.testing.assert_allclose(q[:, :2], p[:, :2], atol=1e-9)
    np.testing.assert_allclose(np.angle(np.exp(1j * (q[:, 2] - p[:, 2]))), 0, atol=1e-9)


def test_none_reproduces_reference_and_starts_at_given_pose():
    t, p = _straight()
    out = integrate_odometry(p, t, get_noise_model("none"), np.random.default_rng(0))
    np.testing.assert_allclose(out, p, atol=1e-12)
    start = np.array([1.0, 2.0, np.pi / 2])
    out = integrate_odometry(p, t, get_noise_model("none"), np.random.default_rng(0), start=start)
    np.testing.assert_allclose(out[-1], [1.0, 2.0 + 10.0, np.pi / 2], atol=1e-9)


def test_paper_bias_statistics_over_seeds():
    model = get_noise_model("paper")
    t = np.arange(0, 100, 1 / 15)  # 100 s at 15 Hz: 10 blocks
    draws = []
    for seed in range(400):
        b = model.biases(t, np.random.default_rng(seed))
        block = np.floor(t[:-1] / 10).astype(int)
        # held: one value per 10 s block, a new one at each block start
        for k in range(10):
            vals = b[block == k]
            assert np.all(vals == vals[0])
        assert np.all(np.any(np.diff(b, axis=0) != 0, axis=1) == (np.diff(block) != 0))
        draws.append(b[np.searchsorted(block, np.arange(10))])
    d = np.concatenate(draws)
    assert d.shape == (4000, 2)
    np.testing.assert_allclose(d.std(axis=0), [0.0075, 0.015], rtol=0.05)
    assert np.all(np.abs(d.mean(axis=0)) < 4 * np.array([0.0075, 0.015]) / np.sqrt(len(d)))


def test_white_redraws_every_step():
    model = get_noise_model("white")
    t = np.arange(0, 20, 1 / 15)
    b = model.biases(t, np.random.default_rng(0))
    assert np.all(np.diff(b, axis=0) != 0)
    np.testing.assert_allclose(b.std(axis=0), [0.0075, 0.015], rtol=0.1)


def test_integrated_drift_follows_the_held_bias():
    # a straight 1 m/s run for 9.9 s stays inside one block: distance grows by b_v * T, heading by b_w * T
    t, p = _straight(n=149)
    model = get_noise_model("paper")
    out = integrate_odometry(p, t, model, np.random.default_rng(5))
    bv, bw = model.biases(t, np.random.default_rng(5))[0]
    T = t[-1] - t[0]
    assert out[-1, 2] == pytest.approx(bw * T, rel=1e-9)
    travelled = np.sum(np.linalg.norm(np.diff(out[:, :2], axis=0), axis=1))
    assert travelled == pytest.approx(p[-1, 0] + bv * T, rel=1e-9)


def test_drift_grows_with_time_across_seeds():
    t, p = _straight(n=1501)  # 100 s
    ends = np.array([integrate_odometry(p, t, get_noise_model("paper"), np.random.default_rng(s))[-1] for s in range(200)])
    # heading: sum of 10 held draws of 10 s each -> std 0.015 * 10 * sqrt(10)
    assert ends[:, 2].std() == pytest.approx(0.015 * 10 * np.sqrt(10), rel=0.15)


def test_moving_only_leaves_a_standing_robot_alone():
    t = np.arange(60) / 15
    p = np.zeros((60, 3))
    drift = integrate_odometry(p, t, get_noise_model("paper"), np.random.default_rng(0))
    still = integrate_odometry(p, t, get_noise_model("paper", moving_only=True), np.random.default_rng(0))
    assert np.abs(drift).max() > 0
    np.testing.assert_array_equal(still, p)


def test_seeded_and_deterministic():
    t, p = _straight()
    m = get_noise_model("paper")
    a = integrate_odometry(p, t, m, np.random.default_rng(7))
    b = integrate_odometry(p, t, m, np.random.default_rng(7))
    c = integrate_odometry(p, t, m, np.random.default_rng(8))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_bad_inputs():
    with pytest.raises(InputError, match="increase"):
        integrate_odometry(np.zeros((3, 3)), [0.0, 0.0, 1.0], get_noise_model("none"), np.random.default_rng(0))
    with pytest.raises(InputError, match="timestamps"):
        integrate_odometry(np.zeros((3, 3)), [0.0, 1.0], get_noise_model("none"), np.random.default_rng(0))
