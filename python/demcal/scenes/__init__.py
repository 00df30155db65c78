"""Lab-test scenes: the draw-down test (SPEC §8) on a described rig, the lifting cylinder, and a small
poured heap; :mod:`demcal.scenes.registry` lists the ones run by name."""

from demcal.scenes.drawdown import DrawDown, DrawDownResult
from demcal.scenes.fill import rain_fill, settle
from demcal.scenes.lifting import HeapTestResult, LiftingCylinder
from demcal.scenes.poured_heap import HeapResult, poured_heap
from demcal.scenes.registry import SCENES, Scene, check_options, get_scene
from demcal.scenes.rig import PRESETS, Fill, Flap, LowerBox, Outlet, Rig, StlWall, UpperBox

__all__ = ["DrawDown", "DrawDownResult", "LiftingCylinder", "HeapTestResult", "HeapResult", "poured_heap", "SCENES", "Scene",
           "check_options", "get_scene", "rain_fill", "settle", "Rig", "UpperBox", "LowerBox",
           "Outlet", "Flap", "Fill", "StlWall", "PRESETS"]
