"""Radial basis function networks (the paper's eqs. 41-46)."""

from __future__ import annotations

import numpy as np

from planar_pm._checks import positive_parameter as positive
from planar_pm.errors import InvalidInputError, InvalidParametersError

#: The paper's grid of centre coordinates (text after eq. 61).
PAPER_GRID = (-0.5, -0.25, 0.0, 0.25, 0.5)


def grid_centers(values: tuple[float, ...] = PAPER_GRID) -> np.ndarray:
    """All pairs of ``values``: the ``L = len(values)^2`` centres (L, 2).

    Args:
        values: The centre coordinates on each axis (default the paper's
            :data:`PAPER_GRID`), in the units of ``(e*, e*dot)``.
    """
    v = np.asarray(values, dtype=float)
    a, b = np.meshgrid(v, v, indexing="ij")
    return np.column_stack((a.ravel(), b.ravel()))


class RBFBank:
    r"""A bank of ``n`` Gaussian RBF networks with shared centres and width.

    Network ``i`` maps its input ``x_i`` (2,) to

    .. math::

        \hat\rho_i = \hat W_i^T R_i(x_i),\qquad
        R_{ij}(x_i) = \exp\left(-\frac{\|x_i - c_j\|^2}{2 m^2}\right)
        \quad\text{(eqs. 41-42)}.

    Args:
        centers: Centre vectors (L, d); default the paper's 5x5 grid.
        width: ``m`` of eq. 41 (the paper does not give it), > 0.
        n: Number of networks (one per actuated joint).
        w0: Initial weights, all entries (the paper: 0.01).
    """

    def __init__(
        self,
        centers: np.ndarray | None = None,
        width: float = 0.25,
        n: int = 3,
        w0: float = 0.01,
    ) -> None:
        try:
            c = grid_centers() if centers is None else np.asarray(centers, dtype=float)
        except (TypeError, ValueError):
            raise InvalidParametersError(
                "centers", centers, "expected a finite (L, d) array"
            ) from None
        if c.ndim != 2 or c.shape[0] < 1 or not np.isfinite(c).all():
            raise InvalidParametersError("centers", centers, "expected a finite (L, d) array")
        self.centers = c
        self.width = positive("width", width)
        self.n = int(n)
        self.w0 = float(w0)
        self._k = 1.0 / (2.0 * self.width**2)
        self._c2 = np.einsum("ld,ld->l", c, c)
        self.reset()

    @property
    def size(self) -> int:
        """``L``, hidden units per network."""
        return int(self.centers.shape[0])

    def reset(self) -> None:
        """Weights back to ``w0`` (eq. 43, ``W_i(0)``)."""
        self.weights = np.full((self.n, self.size), self.w0)

    def basis(self, x: np.ndarray) -> np.ndarray:
        """``R_i(x_i)`` (n, L) for inputs ``x`` (n, d) (eqs. 41, 44).

        Args:
            x: One input per network (n, d), for ASCTC ``x_i = [e*_i,
                e*dot_i]`` (eq. 45).
        """
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n, self.centers.shape[1]):
            raise InvalidInputError("x", x, f"expected shape ({self.n}, {self.centers.shape[1]})")
        # |x - c|^2 = |x|^2 - 2 x.c + |c|^2, one small matrix product
        d2 = (x * x).sum(axis=1)[:, None] - 2.0 * (x @ self.centers.T) + self._c2
        return np.exp(-self._k * np.maximum(d2, 0.0))

    def output(self, x: np.ndarray, R: np.ndarray | None = None) -> np.ndarray:
        """``rho_hat`` (n,) (eq. 46): ``rho_hat_i = W_i^T R_i(x_i)`` (eq. 42).

        Args:
            x: One input per network (n, d), as :meth:`basis`.
            R: :meth:`basis` of ``x`` when already computed (n, L); default
                computed here.
        """
        R = self.basis(x) if R is None else R
        return (self.weights * R).sum(axis=1)
