"""Measure of isotropy (Kim & Khosla; paper Sec. 2.1, DESIGN.md) and sigma_min / sigma_max.

Both are batched over leading axes of ``J`` (..., m, n). A numba version for hot loops is
:func:`modarm.kinematics._kernels.isotropy_one` (tested against :func:`isotropy`).
"""

from __future__ import annotations

import numpy as np

from modarm.errors import RequestError


def _as_J(J) -> np.ndarray:
    J = np.asarray(J, dtype=float)
    if J.ndim < 2:
        raise RequestError(f"J must have shape (..., m, n), got shape {J.shape}")
    return J


def isotropy(J) -> np.ndarray:
    """Geometric over arithmetic mean of the eigenvalues of ``J J^T``.

    ``det(J J^T)^(1/m) / (trace(J J^T) / m)``, in ``[0, 1]``: 1 when all singular values are
    equal, 0 at a singularity (including m > n).

    Parameters
    ----------
    J : array_like, shape (..., m, n)

    Returns
    -------
    mi : ndarray, shape (...)
    """
    J = _as_J(J)
    m = J.shape[-2]
    # eigenvalues of J J^T are the squared singular values (padded with zeros when m > n)
    s = np.linalg.svd(J, compute_uv=False)
    lam = s * s
    tr = lam.sum(-1)
    if J.shape[-1] < m:
        return np.zeros(J.shape[:-2])
    with np.errstate(divide="ignore", invalid="ignore"):
        mean = tr / m
        geo = np.exp(np.log(lam / mean[..., None]).mean(-1))
        out = np.where(tr > 0, geo, 0.0)
    return np.nan_to_num(out, nan=0.0)


def sigma_ratio(J) -> np.ndarray:
    """``sigma_min / sigma_max`` of J over the task dimension (0 when m > n or J = 0).

    Parameters
    ----------
    J : array_like, shape (..., m, n)

    Returns
    -------
    r : ndarray, shape (...)
    """
    J = _as_J(J)
    if J.shape[-1] < J.shape[-2]:
        return np.zeros(J.shape[:-2])
    s = np.linalg.svd(J, compute_uv=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(s[..., 0] > 0, s[..., -1] / s[..., 0], 0.0)
    return r
