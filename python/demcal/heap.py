"""Moved: the poured heap is :mod:`demcal.scenes.poured_heap`, its angle
:func:`demcal.measure.radial_heap_angle`. This name keeps old imports working."""

from __future__ import annotations

import warnings

from demcal.measure import radial_heap_angle
from demcal.scenes.poured_heap import HeapResult, poured_heap

__all__ = ["HeapResult", "poured_heap", "radial_heap_angle"]

warnings.warn("demcal.heap moved to demcal.scenes.poured_heap (and demcal.measure.radial_heap_angle)", DeprecationWarning, stacklevel=2)
