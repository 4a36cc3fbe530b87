"""The k-NN estimators against closed forms (Gaussian entropy, MI of correlated Gaussians).
Tolerances sit well inside each estimator's error here and well below the slips they
guard against: a dropped 2^d cube volume (d·0.69), ψ(k) for log k (0.18), ψ(n) for
ψ(n + 1) in KSG (≳ 0.05), natural log for log2 (×1.44)."""

import numpy as np
import pytest

from uavbridge.knn_info import digamma_int, entropy, kth_distance, mutual_information


def gaussian(d: int, n: int, seed: int) -> tuple[np.ndarray, float]:
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(d, d))
    cov = a @ a.T + 0.5 * np.eye(d)
    h = 0.5 * np.log((2 * np.pi * np.e) ** d * np.linalg.det(cov))
    return rng.multivariate_normal(np.zeros(d), cov, size=n), h


def test_digamma_of_integers():
    # ψ(1) = −γ, ψ(n + 1) = ψ(n) + 1/n
    np.testing.assert_allclose(digamma_int([1, 2, 3, 10]),
                               [-0.5772156649, 0.4227843351, 0.9227843351, 2.2517525891])


@pytest.mark.parametrize("d,n,tol", [(1, 4000, 0.04), (3, 3000, 0.08)])
def test_entropy_of_a_gaussian(d, n, tol):
    x, h = gaussian(d, n, seed=d)
    assert entropy(x) == pytest.approx(h, abs=tol)


def test_entropy_moves_with_scale_by_log_det():
    x, _ = gaussian(2, 2000, seed=5)
    # H(aX) = H(X) + d·log a, exactly for this estimator up to float32 distances
    assert entropy(3.0 * x) - entropy(x) == pytest.approx(2 * np.log(3.0), abs=1e-5)


@pytest.mark.parametrize("rho", [0.0, 0.6, 0.9])
def test_mi_of_correlated_gaussians(rho):
    # X, Y in R², corr(X_i, Y_i) = ρ: I = −log(1 − ρ²), twice −½ log(1 − ρ²)
    rng = np.random.default_rng(11)
    z = rng.normal(size=(3000, 4))
    x, y = z[:, :2], rho * z[:, :2] + np.sqrt(1 - rho**2) * z[:, 2:]
    assert mutual_information(x, y) == pytest.approx(-np.log(1 - rho**2), abs=0.04)


def test_mi_estimate_depends_on_scale_only_through_the_joint_norm():
    # the true MI ignores any rescaling; KSG's joint max norm weighs X against Y, so only a
    # common scale and shifts leave the estimate unchanged (why complexity.py standardises)
    rng = np.random.default_rng(2)
    x = rng.normal(size=(1000, 2))
    y = x[:, :1] + rng.normal(size=(1000, 1))
    base = mutual_information(x, y)
    assert mutual_information(4 * x + 1, 4 * y - 2) == pytest.approx(base, abs=1e-5)
    assert abs(mutual_information(5 * x, 0.1 * y) - base) > 0.1


def test_kth_distance_is_exact_max_norm():
    x = np.array([[0.0, 0.0], [1.0, 0.5], [0.2, -2.0], [3.0, 3.0]])
    # from [0, 0]: max-norm distances 1.0, 2.0, 3.0
    assert kth_distance(x, 1)[0] == 1.0 and kth_distance(x, 2)[0] == 2.0


def test_blocks_give_the_same_answer(monkeypatch):
    import uavbridge.knn_info as ki
    x, _ = gaussian(2, 500, seed=3)
    whole = entropy(x), mutual_information(x[:, :1], x[:, 1:])
    monkeypatch.setattr(ki, "BLOCK_FLOATS", 7 * 500)  # 7 rows a block, a ragged last one
    assert (entropy(x), mutual_information(x[:, :1], x[:, 1:])) == whole


@pytest.mark.parametrize("bad,msg", [(np.zeros((3, 1)), "k must be"),
                                     (np.full((10, 1), np.nan), "NaN"),
                                     (np.zeros((10, 1)), "repeat")])
def test_bad_samples(bad, msg):
    with pytest.raises(ValueError, match=msg):
        entropy(bad)
