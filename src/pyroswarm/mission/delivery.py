"""Random delivery times tau for the mission loop: the planner knows only mu and Sigma (Assumption 1);
the world draws tau from a concrete distribution with exactly those moments.

Lognormal marginals joined by a Gaussian copula. For lognormal tau_i = exp(m_i + s_i Z_i) with
s_i^2 = ln(1 + cv_i^2) and m_i = ln mu_i - s_i^2 / 2, mean and variance are mu_i and sigma_i^2, and
corr(tau_i, tau_k) = (exp(s_i s_k r_ik) - 1) / (cv_i cv_k) for corr(Z_i, Z_k) = r_ik (Johnson and Kotz,
"Continuous Univariate Distributions", lognormal moments). Inverting gives the Gaussian correlation
r_ik = ln(1 + rho_ik cv_i cv_k) / (s_i s_k) that reproduces the target correlation rho = Sigma / (sd sd').
If that matrix is not positive semi-definite (it can fail for strong correlations and large cv), its
negative eigenvalues are clipped and the diagonal reset to 1, and the moments are then approximate.
"""

from __future__ import annotations

import numpy as np

DISTRIBUTIONS = ("lognormal", "normal")


def gaussian_correlation(mu: np.ndarray, sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(m, s, R, root): log-mean, log-sd [I], the Gaussian copula correlation [I, I] for the lognormal
    with mean mu and covariance sigma, and a root of R (root @ root.T = R, also when R is singular),
    from the one eigendecomposition R needs when it is positive semi-definite as built."""
    sd = np.sqrt(np.clip(np.diag(sigma), 0.0, None))
    cv = sd / mu
    s = np.sqrt(np.log1p(cv**2))
    m = np.log(mu) - s**2 / 2.0
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = sigma / np.outer(sd, sd)
        r = np.log1p(rho * np.outer(cv, cv)) / np.outer(s, s)
    r = np.where(np.outer(s, s) > 0, r, 0.0)
    np.fill_diagonal(r, 1.0)
    vals, vecs = np.linalg.eigh(r)
    if vals.min() < -1e-10:
        r = (vecs * np.clip(vals, 0.0, None)) @ vecs.T
        d = np.sqrt(np.diag(r))
        r = r / np.outer(d, d)
        vals, vecs = np.linalg.eigh(r)
    return m, s, r, vecs * np.sqrt(np.clip(vals, 0.0, None))


_LAST: list = []  # [mu, sigma, (m, s, root)] of the last lognormal draw


def _copula(mu: np.ndarray, sigma: np.ndarray):
    """(m, s, root) of `gaussian_correlation`, kept for the last (mu, sigma) asked: a slot's instance
    is drawn from again and again with the same arrays (the env, and every candidate and sample of the
    rollout and the engine check), and a big fire's eigendecomposition is the costly part. The arrays
    are compared by identity, so an instance's mu and sigma must not be changed in place."""
    if _LAST and _LAST[0] is mu and _LAST[1] is sigma:
        return _LAST[2]
    m, s, _, root = gaussian_correlation(mu, sigma)
    _LAST[:] = [mu, sigma, (m, s, root)]
    return m, s, root


_SUBSETS: list = []  # [mu, sigma, cells bytes, (m, s, root)] of recent subset draws, newest last
SUBSET_CACHE = 32


def sample_tau_at(mu: np.ndarray, sigma: np.ndarray, cells: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Lognormal delivery times [I] drawn at `cells` only (distinct instance cell indices), nan
    elsewhere: the joint law of those cells' times is the full draw's (a Gaussian copula's margin on
    a subset is the copula of its correlation sub-block; r_ik depends on cells i and k alone), at the
    cost of a k x k eigendecomposition instead of I x I. For the engine runs that score plans
    (rollout, the engine check), which read a drop's time only where a sortie flies; the mission
    itself draws every cell (`sample_tau`), so its random stream is unchanged."""
    out = np.full(mu.shape[0], np.nan)
    cells = np.asarray(cells, dtype=np.int64)
    if cells.size == 0:
        return out
    key = cells.tobytes()
    hit = next((e for e in _SUBSETS if e[0] is mu and e[1] is sigma and e[2] == key), None)
    if hit is None:
        m, s, _, root = gaussian_correlation(mu[cells], sigma[np.ix_(cells, cells)])
        hit = [mu, sigma, key, (m, s, root)]
        _SUBSETS.append(hit)
        del _SUBSETS[:-SUBSET_CACHE]
    m, s, root = hit[3]
    out[cells] = np.exp(m + s * (rng.standard_normal(cells.size) @ root.T))
    return out


def sample_tau(
    mu: np.ndarray,
    sigma: np.ndarray,
    rng: np.random.Generator,
    size: int | None = None,
    distribution: str = "lognormal",
) -> np.ndarray:
    """Draw tau [I] (or [size, I]) minutes with mean mu and covariance sigma. `normal` is the Gaussian
    with those moments, truncated at 0 (a stress case for the Chebyshev bound, slightly biased up)."""
    n = mu.shape[0]
    shape = (1 if size is None else size, n)
    if n == 0:
        return np.zeros(shape[1:] if size is None else shape)
    if distribution == "normal":
        chol = np.linalg.cholesky(sigma + 1e-12 * np.eye(n))
        out = np.maximum(0.0, mu + rng.standard_normal(shape) @ chol.T)
    elif distribution == "lognormal":
        m, s, root = _copula(mu, sigma)
        z = rng.standard_normal(shape) @ root.T
        out = np.exp(m + s * z)
    else:
        raise ValueError(f"delivery distribution must be one of {DISTRIBUTIONS}, got {distribution!r}")
    return out[0] if size is None else out
