"""Lab-test scenes: the draw-down test (SPEC §8) on a described rig, and the lifting-cylinder heap."""

from demcal.scenes.drawdown import DrawDown, DrawDownResult
from demcal.scenes.fill import rain_fill, settle
from demcal.scenes.lifting import HeapTestResult, LiftingCylinder
from demcal.scenes.rig import PRESETS, Fill, Flap, LowerBox, Outlet, Rig, StlWall, UpperBox

__all__ = ["DrawDown", "DrawDownResult", "LiftingCylinder", "HeapTestResult", "rain_fill", "settle", "Rig", "UpperBox", "LowerBox",
           "Outlet", "Flap", "Fill", "StlWall", "PRESETS"]
