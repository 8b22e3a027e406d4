"""The D435-like depth noise model: range-dependent, seeded, quantised, with edge dropouts."""

from __future__ import annotations

import numpy as np
import pytest

from robonav.sensing.noise import D435, DepthNoiseModel


def _flat(z, shape=(120, 160)):
    return np.full(shape, z, np.float32)


def test_noise_grows_with_range_like_stereo():
    rng = np.random.default_rng(0)
    stds = {}
    for z in (0.7, 1.4):
        noisy = D435.apply_depth(_flat(z), rng)
        v = noisy[noisy > 0] - z
        stds[z] = v.std()
        assert abs(v.mean()) < 0.3 * D435.sigma_m(z) + 0.001  # unbiased within quantisation
        assert 0.6 * D435.sigma_m(z) < v.std() < 1.5 * D435.sigma_m(z) + 0.0005
    # sigma ~ z^2: doubling the range multiplies the error by about four
    assert 3.0 < stds[1.4] / stds[0.7] < 5.5


def test_same_seed_same_frame_and_different_seed_differs():
    z = _flat(1.0)
    a = D435.apply_depth(z, np.random.default_rng(7))
    b = D435.apply_depth(z, np.random.default_rng(7))
    c = D435.apply_depth(z, np.random.default_rng(8))
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_quantised_to_the_depth_unit_and_range_limited():
    z = _flat(1.2)
    z[:10] = 5.0   # beyond the range
    z[10:20] = 0.1  # too near
    noisy = D435.apply_depth(z, np.random.default_rng(1))
    assert np.all(noisy[:20] == 0)
    v = noisy[noisy > 0].astype(np.float64)
    assert np.allclose(np.round(v / D435.depth_unit_m) * D435.depth_unit_m, v, atol=2e-6)


def test_dropouts_concentrate_at_depth_edges():
    z = _flat(1.5, (100, 200))
    z[:, 100:] = 1.0   # a near surface on the right half: an edge at column 100
    model = DepthNoiseModel(speckle_dropout_prob=0.0)
    noisy = model.apply_depth(z, np.random.default_rng(2))
    dropped = noisy == 0
    assert dropped[:, 95:102].mean() > 0.3            # shadow band + edge dropouts
    assert dropped[:, :60].mean() == 0.0              # far from the edge: no dropouts
    assert dropped[:, 140:].mean() == 0.0


def test_stereo_shadow_matches_the_brute_force_definition():
    rng = np.random.default_rng(3)
    disp = rng.uniform(10, 40, (30, 90))
    disp[:, 40:55] += 18
    ref = np.zeros(disp.shape, bool)
    for s in range(1, D435.max_shadow_px + 1):
        ref[:, :-s] |= (disp[:, s:] - disp[:, :-s]) >= s
    assert np.array_equal(D435._stereo_shadow(disp), ref)


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="edge_dropout_prob"):
        DepthNoiseModel(edge_dropout_prob=1.5)
    with pytest.raises(ValueError, match="baseline_m"):
        DepthNoiseModel(baseline_m=0.0)
