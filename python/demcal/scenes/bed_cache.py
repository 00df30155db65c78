"""Filled, settled beds kept on disk and reused, keyed by everything that made them.

A scene's fill (particles rained or poured in, then settled) is most of a short run's cost and
does not depend on the friction a calibration trial tries, provided the fill itself runs with a
fixed friction (``fill_mu_s`` / ``fill_mu_r`` of :class:`demcal.scenes.DrawDown`). A
:class:`BedCache` keeps each such bed as an engine checkpoint, ``bed-<key>.ckpt``, next to a
``bed-<key>.json`` that lists its inputs in full. The key is the :func:`demcal.fingerprint` of
those inputs (the rig, the PSD, the particle count and packing seed, the material, the contact
model, the fill's friction and method, the time step, the demcal version and this module's
format), so a changed input never reuses a wrong bed: it has another key. The inputs written in
the JSON are compared again on loading (a guard against a hash collision or a hand-edited file).

Beds are written to a temporary name and renamed (the engine's checkpoints already are), so a
crash mid-save leaves no half bed under the final name; an unreadable bed is rebuilt with a
warning. Two processes that need the same bed at once (the first trials of a calibration) take a
lock on ``bed-<key>.lock``: the second waits and loads what the first built.
"""

from __future__ import annotations

import contextlib
import json
import os
import warnings
from pathlib import Path
from typing import Any, Iterator

from demcal._core import Simulation
from demcal.errors import DemError
from demcal.atomic import write_atomic
from demcal.fingerprint import canonical, fingerprint, results_version

__all__ = ["BedCache", "BED_FORMAT"]

#: Bumped whenever what a cached bed holds, or how a scene fills, changes.
BED_FORMAT = 1


class BedCache:
    """A folder of cached beds (created on first save)."""

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.folder = Path(folder)

    @staticmethod
    def key(inputs: dict[str, Any]) -> str:
        """The bed's key: the fingerprint of its inputs, the results version and the format."""
        return fingerprint(BedCache._stamped(inputs))

    @staticmethod
    def _stamped(inputs: dict[str, Any]) -> dict[str, Any]:
        return {"inputs": inputs, **results_version(), "bed_format": BED_FORMAT}

    def path(self, key: str) -> Path:
        return self.folder / f"bed-{key}.ckpt"

    @contextlib.contextmanager
    def lock(self, key: str) -> Iterator[None]:
        """Holds an exclusive lock on the bed `key` (released when the process ends, however)."""
        self.folder.mkdir(parents=True, exist_ok=True)
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX: no lock, two builders at worst
            yield
            return
        with open(self.folder / f"bed-{key}.lock", "a") as f:
            fcntl.flock(f, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(f, fcntl.LOCK_UN)

    def load(self, inputs: dict[str, Any], threads: int | None = None) -> tuple[Simulation, dict[str, Any]] | None:
        """The cached bed for `inputs` and its record, or None if there is none (or it is
        unreadable, with a warning)."""
        key = self.key(inputs)
        ckpt, meta = self.path(key), self.path(key).with_suffix(".json")
        if not (ckpt.exists() and meta.exists()):
            return None
        try:
            record = json.loads(meta.read_text())
            if canonical(record.get("key_data")) != canonical(self._stamped(inputs)):
                raise ValueError("its recorded inputs differ from this run's")
            sim = Simulation.load(ckpt, threads=threads)
        except (DemError, ValueError, OSError) as e:
            warnings.warn(f"cached bed {ckpt} not used ({e}); building it again", RuntimeWarning, stacklevel=3)
            return None
        return sim, record

    def save(self, inputs: dict[str, Any], sim: Simulation, extra: dict[str, Any]) -> Path:
        """Writes the bed of `inputs` (the checkpoint first, then its record) and returns its path."""
        self.folder.mkdir(parents=True, exist_ok=True)
        key = self.key(inputs)
        ckpt = self.path(key)
        sim.save(ckpt)
        record = {"key": key, "key_data": self._stamped(inputs), **extra}
        meta = ckpt.with_suffix(".json")
        write_atomic(meta, json.dumps(record, indent=2, sort_keys=True))
        return ckpt
