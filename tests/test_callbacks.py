"""SparseJacobianCallback: values, sparse Jacobians, zero second derivatives, NaN inputs."""

import casadi as ca
import numpy as np
import pytest

from firmopt.callbacks import SparseJacobianCallback, triplet_sparsity


def test_triplet_sparsity_places_values_in_triplet_order():
    sparsity, slot = triplet_sparsity(3, 4, [2, 0, 1, 0], [1, 1, 3, 0])
    nz = np.empty(4)
    nz[slot] = [10.0, 20.0, 30.0, 40.0]
    dense = np.array(ca.DM(sparsity, nz))
    expected = np.zeros((3, 4))
    expected[2, 1], expected[0, 1], expected[1, 3], expected[0, 0] = 10, 20, 30, 40
    np.testing.assert_array_equal(dense, expected)
    with pytest.raises(ValueError, match="distinct"):
        triplet_sparsity(2, 2, [0, 0], [1, 1])


def _product_callback(calls):
    """y = [x[0, 0] * x[1, 1], z[0]^2] for x 2x2 and z 1x1 (vec(x) column-major: x[1, 1] is entry 3)."""

    def values(x, z):
        calls.append("values")
        return np.array([x[0, 0] * x[1, 1], z[0, 0] ** 2])

    def jacobians(x, z):
        calls.append("jacobians")
        return np.array([x[1, 1], x[0, 0]]), np.array([2 * z[0, 0]])

    patterns = [([0, 0], [0, 3]), ([1], [0])]
    return SparseJacobianCallback("product", [(2, 2), (1, 1)], 2, patterns, values, jacobians)


def test_values_and_jacobians_through_casadi():
    calls = []
    f = _product_callback(calls)
    x, z = ca.MX.sym("x", 2, 2), ca.MX.sym("z")
    y = f(x, z)
    J = ca.Function("J", [x, z], [y, ca.jacobian(y, ca.vertcat(ca.vec(x), z))])
    xv, zv = np.array([[2.0, 5.0], [7.0, 3.0]]), 4.0
    yv, Jv = J(xv, zv)
    np.testing.assert_allclose(np.array(yv).ravel(), [6.0, 16.0])
    expected = np.zeros((2, 5))
    expected[0, 0], expected[0, 3], expected[1, 4] = 3.0, 2.0, 8.0
    np.testing.assert_allclose(np.array(Jv), expected)
    assert Jv.sparsity().nnz() == 3  # the pattern survives: no dense Jacobian
    assert calls.count("jacobians") >= 1


def test_second_derivatives_are_zero():
    f = _product_callback([])
    x, z = ca.MX.sym("x", 2, 2), ca.MX.sym("z")
    v = ca.vertcat(ca.vec(x), z)
    H = ca.Function("H", [x, z], [ca.hessian(ca.sum1(f(x, z)), v)[0]])
    np.testing.assert_array_equal(np.array(H(np.eye(2), 1.0)), np.zeros((5, 5)))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input_gives_nan_without_calling(bad):
    calls = []
    f = _product_callback(calls)
    x = np.array([[1.0, bad], [0.0, 1.0]])
    y = np.array(f(x, 1.0)).ravel()
    assert np.isnan(y).all()
    jac_x, jac_z = f.jacobian()(x, 1.0, y)
    entries = np.array(jac_x.nonzeros() + jac_z.nonzeros())
    assert entries.size == 3 and np.isnan(entries).all()
    assert calls == []


def test_bad_construction():
    with pytest.raises(ValueError, match="one Jacobian pattern per input"):
        SparseJacobianCallback("f", [(1, 1)], 1, [], lambda x: x, lambda x: [x])
    with pytest.raises(ValueError, match="order"):
        SparseJacobianCallback("f", [(1, 1)], 1, [([0], [0])], lambda x: x, lambda x: [x], order=2)
