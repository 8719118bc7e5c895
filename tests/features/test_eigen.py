"""The closed-form 3x3 eigen solver against numpy's eigh, including degenerate spectra."""

import numpy as np
import pytest

from pcss.features.kernels import eig3


def _spectra(rng, n):
    """Eigenvalue triples of every shape the features meet: generic, lines, discs, planes,
    near-isotropic, exactly repeated, zero."""
    out = []
    for t in range(n):
        kind = t % 7
        if kind == 0:
            l = np.sort(rng.uniform(0, 1, 3))[::-1]
        elif kind == 1:   # line: l2, l3 << l1
            l2 = 10 ** rng.uniform(-12, -1)
            l = np.array([1.0, l2, l2 * 10 ** rng.uniform(-6, 0)])
        elif kind == 2:   # disc: l1 ~ l2 >> l3
            l = np.array([1.0, 1.0 - 10 ** rng.uniform(-12, -1), 10 ** rng.uniform(-12, -1)])
        elif kind == 3:   # near-isotropic
            l = 1.0 + np.array([0.0, -1.0, -2.0]) * 10 ** rng.uniform(-14, -3)
        elif kind == 4:   # plane of three points: l3 = 0
            l = np.array([1.0, rng.uniform(1e-6, 1), 0.0])
        elif kind == 5:   # exactly repeated small pair
            l = np.array([1.0, 0.5, 0.5])
        else:             # exactly repeated large pair
            l = np.array([2.0, 2.0, 0.1])
        out.append(l * 10 ** rng.uniform(-6, 2))
    return out


def test_eigenvalues_and_normal_match_numpy():
    rng = np.random.default_rng(0)
    for l in _spectra(rng, 7000):
        Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        A = (Q * l) @ Q.T
        A = (A + A.T) / 2
        l1, l2, l3, nx, ny, nz = eig3(A[0, 0], A[0, 1], A[0, 2], A[1, 1], A[1, 2], A[2, 2])
        w = np.linalg.eigvalsh(A)[::-1]
        scale = w[0]
        assert l1 >= l2 >= l3
        np.testing.assert_allclose([l1, l2, l3], w, rtol=0, atol=1e-13 * scale)
        n = np.array([nx, ny, nz])
        assert abs(np.linalg.norm(n) - 1) < 1e-12
        # an eigenvector of the smallest eigenvalue (any one where it is repeated)
        assert np.linalg.norm(A @ n - l3 * n) <= 1e-12 * scale


def test_small_eigenvalues_of_lines_keep_relative_precision():
    """A line's l2 and l3 come from the deflated 2x2 problem, not the closed form's
    cancellation: they stay accurate relative to themselves, not only to l1."""
    rng = np.random.default_rng(1)
    for _ in range(500):
        Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        l = np.array([1.0, 1e-6, 3e-7])
        A = (Q * l) @ Q.T
        A = (A + A.T) / 2
        r = eig3(A[0, 0], A[0, 1], A[0, 2], A[1, 1], A[1, 2], A[2, 2])
        np.testing.assert_allclose(r[1:3], l[1:], rtol=1e-7)


@pytest.mark.parametrize("A, expected", [
    (np.zeros((3, 3)), (0.0, 0.0, 0.0)),
    (np.eye(3) * 2.5, (2.5, 2.5, 2.5)),
    (np.diag([3.0, 2.0, 1.0]), (3.0, 2.0, 1.0)),
    (np.diag([1.0, 3.0, 2.0]), (3.0, 2.0, 1.0)),
])
def test_special_matrices(A, expected):
    r = eig3(A[0, 0], A[0, 1], A[0, 2], A[1, 1], A[1, 2], A[2, 2])
    np.testing.assert_allclose(r[:3], expected, atol=1e-15)
    assert abs(np.linalg.norm(r[3:]) - 1) < 1e-12
