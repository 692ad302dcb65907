"""Shared fixtures: the paper's robot and seeded samples of its workspace."""

from __future__ import annotations

import numpy as np
import pytest

import planar_pm as pp


@pytest.fixture(scope="session")
def robot() -> pp.RRR3Robot:
    return pp.RRR3Robot.paper()


def sample_poses(robot: pp.RRR3Robot, n: int, seed: int, modes=None) -> np.ndarray:
    """``n`` platform poses in the workspace (reachable, non-singular), seeded."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        X = np.array([rng.uniform(0.2, 0.8), rng.uniform(0.1, 0.7), rng.uniform(-np.pi, np.pi)])
        if robot.in_workspace(X, modes):
            out.append(X)
    return np.array(out)


@pytest.fixture(scope="session")
def poses(robot: pp.RRR3Robot) -> np.ndarray:
    return sample_poses(robot, 250, seed=20261214)


def angle_diff(a, b):
    return (np.asarray(a) - np.asarray(b) + np.pi) % (2 * np.pi) - np.pi
