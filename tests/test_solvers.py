"""The core's two Newton methods on small problems with known answers."""

from __future__ import annotations

import numpy as np

from planar_pm.core import solvers


def _circle_line():
    """x^2 + y^2 = 4, y = x / 2 + 0.5: two roots; from (1, 1) Newton reaches the right one."""

    def evaluate(x):
        r = np.array([x[0] ** 2 + x[1] ** 2 - 4.0, x[1] - 0.5 * x[0] - 0.5])
        return float(np.abs(r).max()), r

    def jacobian(x):
        return np.array([[2 * x[0], 2 * x[1]], [-0.5, 1.0]])

    a, b, c = 1.25, 0.5, 0.25 - 4.0  # (1.25) x^2 + 0.5 x - 3.75 = 0
    root = (-b + np.sqrt(b * b - 4 * a * c)) / (2 * a)
    return evaluate, jacobian, np.array([root, 0.5 * root + 0.5])


def test_newton_converges_quadratically_to_the_root_near_the_start():
    evaluate, jacobian, root = _circle_line()
    trace = []

    def logged(x):
        out = evaluate(x)
        trace.append(out[0])
        return out

    sol = solvers.newton(logged, jacobian, np.array([1.0, 1.0]), np.arange(2), 1e-14, 50, 1e-11)
    assert sol.converged and sol.iterations <= 6
    assert np.abs(sol.x - root).max() <= 1e-14
    errs = [e for e in trace if e > 1e-12]
    assert all(b <= 5 * a * a for a, b in zip(errs, errs[1:]) if a < 0.1)  # quadratic


def test_newton_reports_a_singular_jacobian_and_the_limit():
    def evaluate(x):
        return abs(x[0] - 1.0), np.array([x[0] - 1.0])

    sol = solvers.newton(
        evaluate, lambda x: np.zeros((1, 1)), np.array([0.0]), np.arange(1), 1e-14, 5, 1e-11
    )
    assert sol.reason == solvers.SINGULAR and not sol.converged and sol.x[0] == 0.0
    evaluate2, jacobian2, _ = _circle_line()
    sol = solvers.newton(evaluate2, jacobian2, np.array([1.0, 1.0]), np.arange(2), 1e-14, 1, 1e-11)
    assert sol.reason == solvers.LIMIT and sol.iterations == 1


def test_newton_solves_only_the_given_columns():
    def evaluate(x):
        r = np.array([x[1] - 2.0 * x[0]])
        return abs(r[0]), r

    start = np.array([3.0, 0.0])
    sol = solvers.newton(
        evaluate, lambda x: np.array([[-2.0, 1.0]]), start, np.array([1]), 1e-14, 10, 1e-11
    )
    assert sol.converged and sol.x[0] == 3.0 and abs(sol.x[1] - 6.0) <= 1e-14
    assert start[1] == 0.0  # the start is not modified


def test_levenberg_marquardt_descends_from_a_singular_start_and_at_a_double_root():
    evaluate, jacobian, root = _circle_line()
    sol = solvers.levenberg_marquardt(
        evaluate, jacobian, np.array([0.0, 0.0]), np.arange(2), 1e-14, 100
    )
    assert sol.converged and evaluate(sol.x)[0] <= 1e-14  # J is singular at the start

    def double(x):  # x^2 = 0: J singular at the root, Newton's rate only linear
        r = np.array([x[0] ** 2])
        return abs(r[0]), r

    sol = solvers.levenberg_marquardt(
        double,
        lambda x: np.array([[2 * x[0]]]),
        np.array([1.0]),
        np.arange(1),
        1e-15,
        200,
        trials=16,
        accept_at_tol=False,
    )
    assert sol.residual <= 1e-15 and abs(sol.x[0]) <= 1e-7


def test_levenberg_marquardt_stops_on_a_non_finite_merit():
    def evaluate(x):
        return float("inf"), np.array([np.inf])

    sol = solvers.levenberg_marquardt(
        evaluate, lambda x: np.ones((1, 1)), np.array([0.0]), np.arange(1), 1e-14, 10
    )
    assert sol.iterations == 0 and not sol.converged
