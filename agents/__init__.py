"""Tuners of the robot size factor lam (and other controller parameters).

``agents.grid`` holds the paper's Algorithm 2.
"""

from .grid import GridResult, algorithm2, lambda_grid

__all__ = ["GridResult", "algorithm2", "lambda_grid"]
