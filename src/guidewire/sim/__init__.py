"""The guidewire simulation: pymunk only, no gymnasium. Units mm, g, s; forces in micronewton [uN].

Model
-----
- **Chain.** The wire is a chain of rigid segment bodies (capsules of the wire diameter): short elements
  in the J-tip, longer ones in the shaft. Neighbours share an end point held by a ``PivotJoint`` (a stiff
  constraint in place of the paper's damped linear spring: the wire is practically inextensible, and a
  constraint is stable at the coarse substep where a stiff spring is not) and are bent back to their rest
  angle by a ``DampedRotarySpring`` of stiffness EI / l (bending stiffness over the mean element length),
  damped at a fraction of critical. Elements do not collide with each other.
- **Scaling.** The bending stiffness is about 1/2000 of a real 0.035 inch wire's and the mass 20x, the
  elements' moments of inertia 10x a rod's: so the explicit rotary springs are stable at a 6.7 ms substep
  (20 per control step) and the wall forces come out at the paper's scale (a few mN mean, tens of mN peak
  when the wire is pushed into the arch; ``benchmarks/sim_calibration.py``).
- **Inserted length.** Only the inserted part is simulated. The base element's proximal end sits between
  0 and one shaft element length past the insertion point; when the drive pushes it one element length in,
  a new element enters behind it on the insertion axis; when it is pulled back past the insertion point,
  the base element leaves. The inserted length is the elements' length plus the base end's offset; it never
  goes below the tip plus one shaft element, nor above the working length.
- **Drive.** A kinematic pusher on the insertion axis moves at the commanded velocity (clipped to the
  limits). It is coupled to the base end by a ``PivotJoint`` whose ``max_force`` is the drive force limit
  and a ``GearJoint`` whose ``max_force`` holds the base along the axis; each substep the pusher is put back
  level with the base end, so the drive is a force-limited velocity servo that slips, rather than winds
  up, when the wire is stuck (a kinematic base of unbounded force buckles the chain through the walls).
- **Rotation.** In 2D the axial rotation acts through the tip: the rest angles of the tip joints are the
  J-bend times cos(rotation), so a turn by pi mirrors the tip about the wire axis.
- **Walls.** Static capsule segments along the (slightly simplified) wall rings, 1 mm thick and set back
  outward so their surface lies 0.2 mm inside the true wall: thick against tunnelling, inset so that a
  pressed contact's overlap rarely puts a joint outside the true lumen. pymunk multiplies frictions: walls
  have 1, the wire has ``wall_friction``.
- **Contact force.** The solver's contact impulse of each wire-wall pair divided by the substep is its
  force; see ``guidewire.sim.contact`` for the aggregation over a control step.
- **Failure.** NaN, an element faster than ``max_speed_mm_s`` or a joint escaped from the lumen (more
  than ``ESCAPE_DEPTH_MM`` = 0.8 mm outside it, past the wall capsules' centre lines) make the step
  return ``sim_error=True`` (and every later step until ``reset``), never an exception.

The sim is deterministic: a new space per reset, no randomness, bodies and joints added and removed in a
fixed order.
"""

from guidewire.sim.vessel import Vessel
from guidewire.sim.wire import StepResult, WireSim

__all__ = ["StepResult", "Vessel", "WireSim"]
