"""Lab-test scenes: the draw-down test (SPEC §8)."""

from demcal.scenes.drawdown import DrawDown, DrawDownResult
from demcal.scenes.fill import rain_fill, settle

__all__ = ["DrawDown", "DrawDownResult", "rain_fill", "settle"]
