"""Prescribed wall motion, passed as ``motion=`` to ``add_box``, ``add_mesh`` and ``add_stl``
(one motion or a list of them, composed).

- ``Translate(velocity, start=0.0, stop=inf)``: constant velocity (m/s) during [start, stop) s.
- ``Rotate(axis_point, axis, omega, start=0.0, stop=inf)``: constant angular speed omega (rad/s,
  right-hand rule about ``axis``) about the lab-fixed axis through ``axis_point``.

The wall's velocity at the contact point enters the contact's relative velocity, and its angular
velocity enters rolling resistance. A flap that slides out along y from t = 0.8 s to 1.0 s:
``Translate((0, 0.5, 0), start=0.8, stop=1.0)``.
"""

from __future__ import annotations

from demcal._core import Rotate, Translate

__all__ = ["Translate", "Rotate"]
