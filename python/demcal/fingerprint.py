"""Fingerprints: a short, stable hash of the inputs that determine a result.

``fingerprint(obj)`` hashes a canonical JSON text of plain data (dicts with string keys, lists,
tuples, strings, numbers, booleans, None): keys sorted, floats written with ``repr`` (so the
same float always gives the same text and two different floats never do), no whitespace. Two
inputs with the same fingerprint are the same input; anything that changes a result must be in
the hashed data. Used to key cached beds (``demcal.scenes.bed_cache``) and to bind a
calibration's trial table to its config (``demcal.calibrate.provenance``).

``results_version()`` is what every fingerprint of a result carries besides its inputs: the
package version and :data:`RESULTS_FORMAT`.
"""

from __future__ import annotations

import hashlib
import json
import math
from typing import Any

__all__ = ["canonical", "fingerprint", "results_version", "RESULTS_FORMAT"]

#: Bumped by any change that alters a result for the same inputs (the contact law, the
#: integrator, a scene's fill or measurement, a default): runs of another results format are
#: never mixed with this one's (calibration tables) or reused (cached beds).
RESULTS_FORMAT = 4  # 4: a draw-down removes pellets thrown out of the rig (escape sinks); 3: mesh sides


def _plain(obj: Any, where: str) -> Any:
    if isinstance(obj, dict):
        if not all(isinstance(k, str) for k in obj):
            raise TypeError(f"{where}: dictionary keys must be strings to be fingerprinted")
        return {k: _plain(v, f"{where}.{k}") for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(obj)]
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, int):
        return obj
    if isinstance(obj, float) or hasattr(obj, "__float__"):
        x = float(obj)
        # repr round-trips; NaN and the infinities get names JSON does not have.
        return {"float": repr(x)} if not math.isfinite(x) else float(repr(x))
    raise TypeError(f"{where}: {type(obj).__name__} cannot be fingerprinted")


def canonical(obj: Any) -> str:
    """The canonical JSON text of `obj` (see the module documentation)."""
    return json.dumps(_plain(obj, "input"), sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


def fingerprint(obj: Any, length: int = 16) -> str:
    """The first `length` hex digits of the SHA-256 of ``canonical(obj)``."""
    return hashlib.sha256(canonical(obj).encode()).hexdigest()[:length]


def results_version() -> dict[str, Any]:
    """The engine's results version: the package version and :data:`RESULTS_FORMAT`."""
    from demcal._core import __version__

    return {"demcal": __version__, "results_format": RESULTS_FORMAT}
