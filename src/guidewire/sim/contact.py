"""Wire-wall contact forces from the solver's impulses.

pymunk calls ``on_contact`` after solving each touching (wire element, wall segment) pair of a substep,
with the element index as handler data. A contact's force is its total impulse (normal and friction)
divided by the substep; the total wall force of a substep is the sum of these magnitudes. Over a control
step the recorder keeps, per element, the impulse summed over all substeps and wall segments, so that
``impulse / control_dt`` is the element's mean force over the step (zero in the substeps it did not touch)
and the element forces sum to the mean over the substeps of the total force.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pymunk


class ContactRecorder:
    """Accumulates contact impulses [uN s] per wire element over one control step."""

    def __init__(self) -> None:
        self._impulse: dict[int, float] = {}
        self._substep_impulse = 0.0
        self.peak_force_uN = 0.0
        """Largest total wall force of a substep in the current control step [uN]."""

    def start_step(self) -> None:
        """Forget the previous control step."""
        self._impulse = {}
        self.peak_force_uN = 0.0

    def start_substep(self) -> None:
        self._substep_impulse = 0.0

    def on_contact(self, arbiter: pymunk.Arbiter, space: pymunk.Space, element: Any) -> None:
        """pymunk post-solve callback; ``element`` is the wire element index (handler data)."""
        impulse = arbiter.total_impulse
        magnitude = math.hypot(impulse.x, impulse.y)
        self._impulse[element] = self._impulse.get(element, 0.0) + magnitude
        self._substep_impulse += magnitude

    def end_substep(self, dt_s: float) -> None:
        """Close a substep of length ``dt_s`` [s]: update the peak total force."""
        force = self._substep_impulse / dt_s
        if force > self.peak_force_uN or not math.isfinite(force):
            self.peak_force_uN = force

    def element_forces(self, control_dt_s: float, n_elements: int) -> tuple[np.ndarray, np.ndarray]:
        """(element indices, mean force over the step [uN]) of the elements that touched, by index.

        An element pulled out during the step is counted with the current base element (index
        ``n_elements - 1``), so the forces still sum to the step's mean total.
        """
        merged: dict[int, float] = {}
        for index in sorted(self._impulse):
            key = min(index, n_elements - 1)
            merged[key] = merged.get(key, 0.0) + self._impulse[index]
        touched = [k for k in sorted(merged) if merged[k] > 0]
        forces = np.array([merged[k] / control_dt_s for k in touched], dtype=float)
        return np.array(touched, dtype=int), forces
