"""Distributions and sampling of uncertain inputs (rockdem.ensembles.distributions, .sampling):
moments against the analytic ones, bounds, Fisher's mean resultant, the copula's rank
correlation, per-member seeds independent of N, Latin hypercube strata, clear errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from rockdem.ensembles.distributions import EnsembleError, parse_distribution
from rockdem.ensembles.sampling import Sampler, get_path

N = 200_000
# Standard error of a mean of N samples is σ/√N ≈ 0.0022 σ: 5 standard errors.
TOL_MEAN = 5 / math.sqrt(N)


def _draw(table, n=N, seed=3):
    d = parse_distribution(table, "x")
    u = np.random.default_rng(seed).random((n, d.n_uniforms))
    return d.values(u)


def test_normal_and_lognormal_moments():
    x = _draw({"dist": "normal", "mean": 35.0, "std": 3.0})
    assert abs(x.mean() - 35.0) < TOL_MEAN * 3.0
    assert abs(x.std() / 3.0 - 1) < 0.01
    y = _draw({"dist": "lognormal", "mean": 20e3, "std": 10e3})
    # mean and std of the variable itself (not of ln X), and ln X normal
    assert abs(y.mean() / 20e3 - 1) < TOL_MEAN * 0.5 * 3
    assert abs(y.std() / 10e3 - 1) < 0.03
    assert abs(stats.skew(np.log(y))) < 0.02


def test_truncation_keeps_bounds_and_matches_truncnorm():
    x = _draw({"dist": "truncated_normal", "mean": 30.0, "std": 5.0, "min": 25.0, "max": 45.0})
    assert x.min() >= 25.0 and x.max() <= 45.0
    ref = stats.truncnorm((25 - 30) / 5, (45 - 30) / 5, loc=30, scale=5)
    assert abs(x.mean() - ref.mean()) < TOL_MEAN * ref.std()
    assert abs(x.std() / ref.std() - 1) < 0.01
    u = _draw({"dist": "uniform", "min": 2.0, "max": 4.0})
    assert u.min() >= 2 and u.max() <= 4 and abs(u.mean() - 3.0) < TOL_MEAN


def test_fisher_mean_resultant_and_mean_pole():
    kappa = 20.0
    d = parse_distribution(
        {"dist": "fisher", "dip": 40.0, "dip_direction": 120.0, "kappa": kappa, "give": "both"},
        "x",
    )
    v = d.values(np.random.default_rng(1).random((N, 2)))
    dip, dd = np.radians(v[:, 0]), np.radians(v[:, 1])
    n = np.column_stack([np.sin(dip) * np.sin(dd), np.sin(dip) * np.cos(dd), np.cos(dip)])
    d0, a0 = math.radians(40.0), math.radians(120.0)
    n0 = np.array([math.sin(d0) * math.sin(a0), math.sin(d0) * math.cos(a0), math.cos(d0)])
    cos_t = n @ n0
    # E[cos θ] = coth κ − 1/κ for the Fisher distribution
    expected = 1 / math.tanh(kappa) - 1 / kappa
    assert abs(cos_t.mean() - expected) < 5 * cos_t.std() / math.sqrt(N)
    mean_pole = n.mean(axis=0) / np.linalg.norm(n.mean(axis=0))
    assert math.degrees(math.acos(min(1.0, mean_pole @ n0))) < 0.1


def _scene():
    return {
        "joint": [
            {
                "name": "plane",
                "friction": {"dist": "normal", "mean": 35.0, "std": 3.0},
                "cohesion": {"dist": "lognormal", "mean": 20e3, "std": 10e3},
                "residual_cohesion": {"ref": "joint.plane.cohesion"},
            }
        ],
        "block": [{"name": "b", "vertices": [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]}],
    }


def test_copula_rank_correlation_and_ref():
    rho = -0.6
    corr = [{"keys": ["joint.plane.friction", "joint.plane.cohesion"], "rho": rho}]
    s = Sampler.from_scene(_scene(), correlation=corr, seed=5)
    x = s.sample(np.arange(50_000), 50_000)
    rs = stats.spearmanr(x[:, 0], x[:, 1])[0]
    # Gaussian copula: Spearman ρs = 6/π asin(ρ/2); its standard error ≈ 1/√n = 0.0045
    assert abs(rs - 6 / math.pi * math.asin(rho / 2)) < 0.02
    m = s.member_scene(x[7])
    j = get_path(m, "joint.plane")
    assert j["friction"] == x[7, 0] and j["cohesion"] == j["residual_cohesion"] == x[7, 1]


def test_member_inputs_independent_of_n_and_order():
    s = Sampler.from_scene(_scene(), seed=11)
    a = s.sample(np.arange(1000), 1000)
    b = s.sample(np.array([999, 3, 500]), 10**6)
    assert np.array_equal(b, a[[999, 3, 500]])
    other = Sampler.from_scene(_scene(), seed=12).sample(np.arange(1000), 1000)
    assert not np.any(other == a)


def test_latin_hypercube_one_member_per_stratum():
    n = 400
    s = Sampler.from_scene(_scene(), seed=2, lhs=True)
    u = s.uniforms(np.arange(n), n)
    for j in range(u.shape[1]):
        assert np.array_equal(np.sort(np.floor(u[:, j] * n)), np.arange(n))
    # member k's stratum does not depend on which members are asked for
    assert np.array_equal(s.uniforms(np.array([17, 5]), n), u[[17, 5]])


@pytest.mark.parametrize(
    "table, words",
    [
        ({"dist": "gauss", "mean": 1.0}, "unknown distribution"),
        ({"dist": "normal", "mean": 1.0}, "missing"),
        ({"dist": "normal", "mean": 1.0, "std": -1.0}, "std"),
        ({"dist": "uniform", "min": 2.0, "max": 1.0}, "min"),
        ({"dist": "lognormal", "mean": -1.0, "std": 1.0}, "lognormal"),
        ({"dist": "normal", "mean": 1.0, "std": 1.0, "sd": 2}, "unknown keys"),
        ({"dist": "normal", "mean": "a", "std": 1.0}, "finite number"),
    ],
)
def test_bad_distribution_names_the_key(table, words):
    with pytest.raises(EnsembleError, match=words) as e:
        parse_distribution(table, "joint.plane.friction")
    assert "joint.plane.friction" in str(e.value)


def test_bad_key_path_and_correlation():
    with pytest.raises(EnsembleError, match="no entry 'nope'"):
        Sampler.from_scene(_scene(), uncertain=[{"key": "joint.nope.friction", "dist": "x"}])
    with pytest.raises(EnsembleError, match="rho"):
        Sampler.from_scene(
            _scene(),
            correlation=[
                {"keys": ["joint.plane.friction", "joint.plane.cohesion"], "rho": 1.5}
            ],  # fmt: skip
        )
