"""Lab-test scenes: the draw-down test (SPEC §8) and the lifting-cylinder heap."""

from demcal.scenes.drawdown import DrawDown, DrawDownResult
from demcal.scenes.fill import rain_fill, settle
from demcal.scenes.lifting import HeapTestResult, LiftingCylinder

__all__ = ["DrawDown", "DrawDownResult", "LiftingCylinder", "HeapTestResult", "rain_fill", "settle"]
