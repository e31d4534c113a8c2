"""Measure of isotropy (paper Sec. 2.1, Kim & Khosla; DESIGN.md) and sigma_min / sigma_max."""

import numpy as np
import pytest
from kin_helpers import planar_chain, random_chain

from modarm.errors import RequestError
from modarm.kinematics import _kernels as K
from modarm.kinematics import isotropy, jacobian, random_q, sigma_ratio, task_jacobian


def test_planar_2r_closed_form():
    """2R with links l1, l2, 2 x 2 positional Jacobian: det(JJ^T) = (l1 l2 sin q2)^2 and
    trace(JJ^T) = l1^2 + 2 l2^2 + 2 l1 l2 cos q2, so
    isotropy = 2 l1 l2 |sin q2| / (l1^2 + 2 l2^2 + 2 l1 l2 cos q2)."""
    rng = np.random.default_rng(0)
    for l1, l2 in rng.uniform(0.2, 2.0, (5, 2)):
        chain = planar_chain([l1, l2])
        q = rng.uniform(-np.pi, np.pi, (50, 2))
        J = task_jacobian(chain, q, "planar-position")
        q2 = q[:, 1]
        expected = 2 * l1 * l2 * np.abs(np.sin(q2)) / (l1**2 + 2 * l2**2 + 2 * l1 * l2 * np.cos(q2))
        np.testing.assert_allclose(isotropy(J), expected, rtol=1e-12, atol=1e-14)
        # best posture: cos q2 = -l2/l1 when l1 >= l2, isotropy 1 iff l1 = sqrt(2) l2
    chain = planar_chain([np.sqrt(2.0), 1.0])
    J = task_jacobian(chain, np.array([0.3, 3 * np.pi / 4]), "planar-position")
    assert isotropy(J) == pytest.approx(1.0, abs=1e-12)
    assert sigma_ratio(J) == pytest.approx(1.0, abs=1e-7)


def test_definition_and_invariances():
    rng = np.random.default_rng(1)
    J = rng.normal(size=(20, 6, 7))
    A = J @ np.swapaxes(J, -1, -2)
    ev = np.linalg.eigvalsh(A)
    expected = np.prod(ev, -1) ** (1 / 6) / (np.trace(A, axis1=-2, axis2=-1) / 6)
    mi = isotropy(J)
    np.testing.assert_allclose(mi, expected, rtol=1e-10)
    assert np.all((mi > 0) & (mi <= 1))
    np.testing.assert_allclose(isotropy(3.7 * J), mi, rtol=1e-12)  # scale free
    Q = np.linalg.qr(rng.normal(size=(6, 6)))[0]
    np.testing.assert_allclose(isotropy(Q @ J), mi, rtol=1e-10)  # rotation of task axes
    np.testing.assert_allclose(sigma_ratio(J), np.sqrt(ev[:, 0] / ev[:, -1]), rtol=1e-10)
    # rows orthonormal -> 1; rank deficient, zero or wide-in-task -> 0
    assert isotropy(np.eye(6, 7)) == pytest.approx(1.0)
    Js = J.copy()
    Js[:, 5] = Js[:, 4]
    np.testing.assert_allclose(isotropy(Js), 0.0, atol=1e-5)
    assert isotropy(np.zeros((6, 7))) == 0.0 and sigma_ratio(np.zeros((6, 7))) == 0.0
    assert isotropy(rng.normal(size=(6, 5))) == 0.0 and sigma_ratio(rng.normal(size=(6, 5))) == 0.0


def test_batched_shapes_and_numba_kernel():
    rng = np.random.default_rng(2)
    chain = random_chain(rng, 7, lock_p=0.2)
    q = random_q(chain, (4, 5), rng)
    J = jacobian(chain, q)
    mi = isotropy(J)
    assert mi.shape == (4, 5) and sigma_ratio(J).shape == (4, 5)
    np.testing.assert_allclose(K.isotropy_flat(J.reshape(-1, 6, chain.dof)), mi.ravel(),
                               rtol=1e-10)
    for i in range(4):
        assert isotropy(J[i, 2]) == pytest.approx(mi[i, 2], rel=1e-12)


def test_bad_shape():
    with pytest.raises(RequestError):
        isotropy(np.ones(3))
