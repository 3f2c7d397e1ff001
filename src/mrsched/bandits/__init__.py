"""Demand estimators for DARTS: ε-mixed Thompson sampling, full information (DESIGN §6)."""

from mrsched.bandits.base import DemandEstimator
from mrsched.bandits.thompson import BetaThompson

__all__ = ["BetaThompson", "DemandEstimator"]
