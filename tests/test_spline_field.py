"""The smooth field's grid, its refinement and its roughness penalty (spline_field.py),
and the penalized least squares of design_gram.py."""
import numpy as np

from tail_ilc_ff.students.design_gram import Gram
from tail_ilc_ff.students.planar_features import FieldDesign
from tail_ilc_ff.students.spline_field import SplineGrid, refinement, roughness


def test_roughness_is_zero_on_linear_fields_and_positive_on_a_bump():
    grid = SplineGrid.covering((-0.2, 0.2, -0.1, 0.1), 0.05)
    nx, ny = grid.n_x + 3, grid.n_y + 3
    ix, iy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    R = roughness(grid)
    assert R.shape == (grid.n_nodes, grid.n_nodes)
    for c in (np.ones(grid.n_nodes), ix.ravel() * 1.0, iy.ravel() * 1.0,
              (3 * ix - 2 * iy + 1).ravel() * 1.0):
        assert abs(c @ R @ c) < 1e-9
    bump = np.zeros(grid.n_nodes)
    bump[(nx // 2) * ny + ny // 2] = 1.0
    assert bump @ R @ bump == 12.0   # (1 + 4 + 1) along x and again along y
    assert np.allclose(R, R.T) and np.linalg.eigvalsh(R).min() > -1e-9


def test_the_refined_grid_holds_the_coarse_fields_exactly():
    coarse = SplineGrid.covering((0.0, 0.3, 0.0, 0.2), 0.1)
    fine, M = refinement(coarse)
    c = np.random.default_rng(1).standard_normal(coarse.n_nodes)
    x, y = np.random.default_rng(2).uniform((0, 0), (0.3, 0.2), (500, 2)).T
    assert np.allclose(coarse.evaluate(c, x, y), fine.evaluate(M @ c, x, y), atol=1e-12)


def test_a_penalized_solve_is_the_penalized_least_squares():
    rng = np.random.default_rng(3)
    design = FieldDesign(3, 1, np.zeros((0, 2)), None, (0.0, 0.0), 1.0)
    X = rng.standard_normal((200, 3))
    f = X @ np.array([1.0, -2.0, 0.5]) + 0.1 * rng.standard_normal(200)
    gram = Gram(design, 1)
    gram.G, gram.b, gram.yy, gram.n = X.T @ X, X.T @ f, float(f @ f), 200
    P = np.array([[4.0, -1.0], [-1.0, 2.0]]) * 50.0    # on the last two columns
    full = np.zeros((3, 3))
    full[1:, 1:] = P
    expected = np.linalg.solve(X.T @ X + full, X.T @ f)
    got = gram.solve(np.arange(3), 0.0, P)
    assert np.allclose(got, expected, rtol=1e-9)
    assert not np.allclose(got, gram.solve(np.arange(3), 0.0), rtol=1e-3)
