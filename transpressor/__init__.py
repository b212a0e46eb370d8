"""transpressor: kinematics of the cuspidal 6R Transpressor robot (Feeß & Weiß)."""

from .robot import Transpressor

__all__ = ["Transpressor"]
__version__ = "0.1.0"
