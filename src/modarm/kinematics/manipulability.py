"""Manipulability measures of a Jacobian: the one home of isotropy, sigma ratio and sigma_min.

Every measure of modarm is computed here, in plain NumPy (batched over leading axes of ``J``
(..., m, n), readable, the tests' oracle) and as numba functions of one Jacobian for the hot
loops (``*_one``, ``scale_into``). The design penalty, the fault tolerance term and margins,
the FTWS critical values, local fault tolerance and the trajectory's ROD tracking all call
these.

* **Measure of isotropy** (Kim & Khosla; paper Sec. 2.1, DESIGN.md): the geometric over the
  arithmetic mean of the eigenvalues of ``J J^T``, ``det(J J^T)^(1/m) / (trace(J J^T) / m)``,
  in ``[0, 1]``: 1 when every singular value is equal, 0 at a singularity (and when m > n).
* **Sigma ratio**: ``sigma_min / sigma_max`` of J over the task dimension m.
* **sigma_min**: the smallest of the m singular values (0 when n < m): the distance, in the
  spectral norm, to the nearest singular Jacobian (the margin of paper Sec. 5).
* **Characteristic-length scaling** (DESIGN.md, "Measure of isotropy"): with ``L`` the task's
  characteristic length, ``J_c = diag(I / L, I) J diag(s)``, ``s_j = L`` for a prismatic
  joint's column and 1 for a revolute one. The position rows become angular rates
  (velocity / L) and a prismatic joint's rate is measured in L per unit time, so every entry
  of ``J_c`` is dimensionless and the measures do not depend on the length unit. A prismatic
  column ``[z; 0]`` is therefore left as it is (``z / L * L``); a revolute one has its
  position rows divided by L.
"""

from __future__ import annotations

import math

import numpy as np

from modarm._jit import njit
from modarm.errors import RequestError


def _as_J(J) -> np.ndarray:
    J = np.asarray(J, dtype=float)
    if J.ndim < 2:
        raise RequestError(f"J must have shape (..., m, n), got shape {J.shape}")
    return J


# ---------------------------------------------------------------------------------------
# NumPy (batched; the references)


def scale_jacobian(J, char_length: float = 1.0, prismatic=None, position=None) -> np.ndarray:
    """The characteristic-length scaled Jacobian ``J_c`` (module docstring), a new array.

    Parameters
    ----------
    J : array_like, shape (..., m, n)
    char_length : float
        L, in the task's length unit.
    prismatic : array_like of bool, shape (n,), optional
        Which columns belong to prismatic joints (default: none).
    position : array_like of bool, shape (m,), optional
        Which rows are linear velocity rows (default: the first three, the ``[v; w]`` layout).

    Returns
    -------
    ndarray, shape (..., m, n)
    """
    Jc = np.array(_as_J(J), dtype=float)
    m = Jc.shape[-2]
    pos = np.arange(m) < 3 if position is None else np.asarray(position, dtype=bool)
    if prismatic is None or not np.any(prismatic):
        Jc[..., pos, :] /= char_length
        return Jc
    pr = np.asarray(prismatic, dtype=bool)
    Jc = np.where(pos[:, None] & ~pr[None, :], Jc / char_length, Jc)
    return np.where(~pos[:, None] & pr[None, :], Jc * char_length, Jc)


def isotropy(J) -> np.ndarray:
    """Measure of isotropy ``det(J J^T)^(1/m) / (trace(J J^T) / m)``, (..., m, n) -> (...).

    In ``[0, 1]``: 1 when all singular values are equal, 0 at a singularity (including m > n).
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
    """``sigma_min / sigma_max`` over the task dimension, (..., m, n) -> (...); 0 when m > n
    or J = 0."""
    J = _as_J(J)
    if J.shape[-1] < J.shape[-2]:
        return np.zeros(J.shape[:-2])
    s = np.linalg.svd(J, compute_uv=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(s[..., 0] > 0, s[..., -1] / s[..., 0], 0.0)
    return r


def sigma_min(J) -> np.ndarray:
    """Smallest of the m singular values of J (m, n), batched: (..., m, n) -> (...); 0 when
    n < m (J cannot have rank m)."""
    J = _as_J(J)
    if J.shape[-1] < J.shape[-2]:
        return np.zeros(J.shape[:-2])
    return np.linalg.svd(J, compute_uv=False)[..., -1]


def measure(J, name: str = "isotropy") -> np.ndarray:
    """The measure called ``name`` ("isotropy" or "sigma_ratio") of J, (..., m, n) -> (...)."""
    if name == "isotropy":
        return isotropy(J)
    if name == "sigma_ratio":
        return sigma_ratio(J)
    raise RequestError(f"unknown manipulability measure {name!r}; expected isotropy or "
                       "sigma_ratio")


# ---------------------------------------------------------------------------------------
# numba (one Jacobian; for the kernels)


@njit(cache=True, _nrt=False)
def scale_into(model, J, Jc, char_length):
    """``Jc = J_c`` of a 6 x dof Jacobian ``J`` (rows ``[v; w]``) whose columns are the free
    joints of ``model`` (a :class:`~modarm.kinematics.model.KernelModel`)."""
    n = J.shape[1]
    for j in range(n):
        if model.prismatic[model.free[j]]:
            for r in range(3):
                Jc[r, j] = J[r, j]
            for r in range(3, 6):
                Jc[r, j] = J[r, j] * char_length
        else:
            for r in range(3):
                Jc[r, j] = J[r, j] / char_length
            for r in range(3, 6):
                Jc[r, j] = J[r, j]


@njit(cache=True, _nrt=True)
def isotropy_one(J):
    """Measure of isotropy of one J (m, n): ``det(J J^T)^(1/m) / (trace(J J^T) / m)``.

    Uses a pivot-free Cholesky of ``J J^T``; 0 when ``J J^T`` is singular (to round-off)
    and when m > n.
    """
    m = J.shape[0]
    n = J.shape[1]
    if n < m:
        return 0.0
    A = np.empty((m, m))
    tr = 0.0
    for i in range(m):
        for j in range(i + 1):
            s = 0.0
            for k in range(n):
                s += J[i, k] * J[j, k]
            A[i, j] = s
            A[j, i] = s
        tr += A[i, i]
    if not tr > 0.0:
        return 0.0
    # log det via Cholesky, scaled by the mean eigenvalue for range safety
    mean = tr / m
    logdet = 0.0
    for j in range(m):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        if not s > 1e-300:
            return 0.0
        ljj = math.sqrt(s)
        A[j, j] = ljj
        logdet += math.log(s / mean)
        for i in range(j + 1, m):
            s2 = A[i, j]
            for k in range(j):
                s2 -= A[i, k] * A[j, k]
            A[i, j] = s2 / ljj
    return math.exp(logdet / m)


@njit(cache=True)
def isotropy_flat(J):
    """Measure of isotropy for a flat batch J (N, m, n) -> (N,)."""
    N = J.shape[0]
    out = np.empty(N)
    for b in range(N):
        out[b] = isotropy_one(J[b])
    return out


@njit(cache=True, _nrt=True)
def sigma_ratio_one(J):
    """``sigma_min / sigma_max`` of one J (m, n) from the eigenvalues of ``J J^T``; 0 when
    ``J J^T`` is singular."""
    m = J.shape[0]
    ev = np.linalg.eigvalsh(J @ J.T)
    if not ev[m - 1] > 0.0 or ev[0] <= 0.0:
        return 0.0
    return math.sqrt(ev[0] / ev[m - 1])


@njit(cache=True)
def _min_eig_small(G, m):
    """Smallest eigenvalue of a symmetric m x m matrix, m <= 3, in closed form (for m = 3
    the trigonometric method; absolute accuracy about eps times the largest eigenvalue)."""
    if m == 1:
        return G[0, 0]
    if m == 2:
        tr = G[0, 0] + G[1, 1]
        det = G[0, 0] * G[1, 1] - G[0, 1] * G[1, 0]
        disc = math.sqrt(max(tr * tr / 4.0 - det, 0.0))
        return tr / 2.0 - disc
    p1 = G[0, 1] ** 2 + G[0, 2] ** 2 + G[1, 2] ** 2
    q = (G[0, 0] + G[1, 1] + G[2, 2]) / 3.0
    p2 = (G[0, 0] - q) ** 2 + (G[1, 1] - q) ** 2 + (G[2, 2] - q) ** 2 + 2.0 * p1
    if p2 <= 1e-300:
        return q
    pp = math.sqrt(p2 / 6.0)
    b00 = (G[0, 0] - q) / pp
    b11 = (G[1, 1] - q) / pp
    b22 = (G[2, 2] - q) / pp
    b01 = G[0, 1] / pp
    b02 = G[0, 2] / pp
    b12 = G[1, 2] / pp
    r = (b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02)
         + b02 * (b01 * b12 - b11 * b02)) / 2.0
    r = min(1.0, max(-1.0, r))
    phi = math.acos(r) / 3.0
    return q + 2.0 * pp * math.cos(phi + 2.0 * math.pi / 3.0)


@njit(cache=True, _nrt=True)
def sigma_min_one(J):
    """Smallest of the m singular values of one J (m, n); 0 when n < m.

    From the smallest eigenvalue of ``J J^T``: in closed form for m <= 3 (the trajectory's
    tight loops), by LAPACK's ``eigvalsh`` otherwise. Accuracy: about ``sqrt(eps)`` times
    sigma_max near zero, ample for comparing with a tolerance or reporting a margin.
    """
    m = J.shape[0]
    n = J.shape[1]
    if n < m:
        return 0.0
    if m <= 3:
        G = np.empty((m, m))
        for a in range(m):
            for b in range(a + 1):
                s = 0.0
                for k in range(n):
                    s += J[a, k] * J[b, k]
                G[a, b] = s
                G[b, a] = s
        return math.sqrt(max(_min_eig_small(G, m), 0.0))
    ev = np.linalg.eigvalsh(J @ J.T)
    return math.sqrt(max(ev[0], 0.0))
