"""Demand estimators for DARTS: ε-mixed Thompson sampling, full information (docs/design.md §6)."""

from mrsched.bandits.base import DemandEstimator
from mrsched.bandits.cooperative import CooperativeThompson
from mrsched.bandits.full_info import FullInformation, KnownDemand
from mrsched.bandits.thompson import BetaThompson

__all__ = ["BetaThompson", "CooperativeThompson", "DemandEstimator", "FullInformation", "KnownDemand"]
