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


@njit(cache=True, _nrt=False)
def isotropy6(J):
    """:func:`isotropy_one` of a 6 x n ``J`` with the same operations in the same order (so
    the same bits), unrolled on scalars and without its scratch allocation (the design
    penalty's isotropy)."""
    if J.shape[1] < 6:
        return 0.0
    a00 = 0.0
    a10 = a11 = 0.0
    a20 = a21 = a22 = 0.0
    a30 = a31 = a32 = a33 = 0.0
    a40 = a41 = a42 = a43 = a44 = 0.0
    a50 = a51 = a52 = a53 = a54 = a55 = 0.0
    for k in range(J.shape[1]):
        j0 = J[0, k]
        j1 = J[1, k]
        j2 = J[2, k]
        j3 = J[3, k]
        j4 = J[4, k]
        j5 = J[5, k]
        a00 += j0 * j0
        a10 += j1 * j0
        a11 += j1 * j1
        a20 += j2 * j0
        a21 += j2 * j1
        a22 += j2 * j2
        a30 += j3 * j0
        a31 += j3 * j1
        a32 += j3 * j2
        a33 += j3 * j3
        a40 += j4 * j0
        a41 += j4 * j1
        a42 += j4 * j2
        a43 += j4 * j3
        a44 += j4 * j4
        a50 += j5 * j0
        a51 += j5 * j1
        a52 += j5 * j2
        a53 += j5 * j3
        a54 += j5 * j4
        a55 += j5 * j5
    tr = 0.0
    tr += a00
    tr += a11
    tr += a22
    tr += a33
    tr += a44
    tr += a55
    if not tr > 0.0:
        return 0.0
    mean = tr / 6
    logdet = 0.0
    s = a00
    if not s > 1e-300:
        return 0.0
    l00 = math.sqrt(s)
    logdet += math.log(s / mean)
    s2 = a10
    l10 = s2 / l00
    s2 = a20
    l20 = s2 / l00
    s2 = a30
    l30 = s2 / l00
    s2 = a40
    l40 = s2 / l00
    s2 = a50
    l50 = s2 / l00
    s = a11
    s -= l10 * l10
    if not s > 1e-300:
        return 0.0
    l11 = math.sqrt(s)
    logdet += math.log(s / mean)
    s2 = a21
    s2 -= l20 * l10
    l21 = s2 / l11
    s2 = a31
    s2 -= l30 * l10
    l31 = s2 / l11
    s2 = a41
    s2 -= l40 * l10
    l41 = s2 / l11
    s2 = a51
    s2 -= l50 * l10
    l51 = s2 / l11
    s = a22
    s -= l20 * l20
    s -= l21 * l21
    if not s > 1e-300:
        return 0.0
    l22 = math.sqrt(s)
    logdet += math.log(s / mean)
    s2 = a32
    s2 -= l30 * l20
    s2 -= l31 * l21
    l32 = s2 / l22
    s2 = a42
    s2 -= l40 * l20
    s2 -= l41 * l21
    l42 = s2 / l22
    s2 = a52
    s2 -= l50 * l20
    s2 -= l51 * l21
    l52 = s2 / l22
    s = a33
    s -= l30 * l30
    s -= l31 * l31
    s -= l32 * l32
    if not s > 1e-300:
        return 0.0
    l33 = math.sqrt(s)
    logdet += math.log(s / mean)
    s2 = a43
    s2 -= l40 * l30
    s2 -= l41 * l31
    s2 -= l42 * l32
    l43 = s2 / l33
    s2 = a53
    s2 -= l50 * l30
    s2 -= l51 * l31
    s2 -= l52 * l32
    l53 = s2 / l33
    s = a44
    s -= l40 * l40
    s -= l41 * l41
    s -= l42 * l42
    s -= l43 * l43
    if not s > 1e-300:
        return 0.0
    l44 = math.sqrt(s)
    logdet += math.log(s / mean)
    s2 = a54
    s2 -= l50 * l40
    s2 -= l51 * l41
    s2 -= l52 * l42
    s2 -= l53 * l43
    l54 = s2 / l44
    s = a55
    s -= l50 * l50
    s -= l51 * l51
    s -= l52 * l52
    s -= l53 * l53
    s -= l54 * l54
    if not s > 1e-300:
        return 0.0
    l55 = math.sqrt(s)
    logdet += math.log(s / mean)
    return math.exp(logdet / 6)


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
