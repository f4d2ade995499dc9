"""Reading the simulation's state through pymunk's batch API instead of one Python call per value; prints JSON.

Two reads of ``guidewire.sim.WireSim`` cost a Python call per body or per contact, and both have a batch
form in pymunk 7.4 (``pymunk.batch``), prototyped here as ``WireSim`` subclasses:

- **Element state** (``BatchedElementsSim``): every control step the sim reads each element's position,
  angle and velocity through pymunk's properties (the failure check, the contact points, the wire points).
  ``get_space_bodies`` copies all of them in one C call. The same doubles, so the same trajectories bit for
  bit: a change that needs no re-run.
- **Contact readout** (``BatchedReadoutSim``, on top): today pymunk calls a Python post-solve callback per
  wire-wall contact per substep (``guidewire.sim.contact.ContactRecorder``). ``get_space_arbiters`` copies
  every arbiter's two body ids and total impulse into one buffer in a single C call; appended over the
  substeps of a control step, the buffer holds everything the callbacks saw, and one numpy pass per control
  step turns it into the same ``StepResult`` fields. pymunk keeps its arbiters in a hash set (the batch
  order) and calls the callbacks in solver order, so the sums of a substep add the same impulses in
  another order: equal to rounding, not bit for bit, so adopting it means re-running every training. The
  hash set is keyed by the shapes' addresses, so its order changes from process to process: summed in
  that order, the forces' last bits would too (training would not repeat itself). The readout sums in a
  canonical order (substep, element, magnitude), and every run checks it across processes (``--digest``).
- **Contact points** (``ArbiterPointsSim``, on top): today each touching element's contact point is the wall
  point nearest to it at the end of the step (a shapely nearest-point query per step). The arbiters carry
  the solver's own contact points; this variant takes the wall-side point of each element's last contact in
  the step. A different definition (the wire moves up to 6.7 mm in a control step, and the wall capsules'
  surface sits 0.2 mm inside the true wall), so the benchmark reports how far the two lie apart.

Two checks and a timing, on heuristic rollouts that reach the branches (as ``sim_speed.py``):

1. Agreement, in lock-step: every variant gets the reference's actions; the wire's joint points must be
   equal bit for bit, the contact forces equal (element state) or equal to rounding (contact readout).
2. Speed: control steps per second of ``env.step`` for each variant, every episode run by all variants
   back to back in one process (this machine's speed drifts by tens of percent between minutes; run back
   to back, the variants share the drift): the speed over all rounds and its ratio to today's sim, with
   the quartiles of the per-episode ratios as their spread; and for no contact readout at all (no forces
   and so no contact points: a floor, not a target).

3. Determinism: a digest of every step's forces, contact points and wire points from two fresh processes
   per variant (different addresses) must agree.

    .venv/bin/python benchmarks/sim_reads.py [--episodes 10] [--repeats 5]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import statistics
import subprocess
import sys
import time

import numpy as np
import pymunk
import pymunk.batch
import shapely

from guidewire.config import load_params
from guidewire.env import AorticArchEnv
from guidewire.env.heuristic import HeuristicController
from guidewire.sim import Vessel, WireSim

ARBITER_FIELDS = (pymunk.batch.ArbiterFields.BODY_A_ID | pymunk.batch.ArbiterFields.BODY_B_ID
                  | pymunk.batch.ArbiterFields.TOTAL_IMPULSE)
"""Per arbiter: two body ids in the int buffer, the total impulse (x, y) [uN s] in the float buffer."""
ARBITER_POINT_FIELDS = ARBITER_FIELDS | pymunk.batch.ArbiterFields.POINT_A_1 | pymunk.batch.ArbiterFields.POINT_B_1
"""The same and the first contact's point on each shape [mm]: floats impulse x, y, point on A x, y, on B x, y."""
BODY_FIELDS = (pymunk.batch.BodyFields.BODY_ID | pymunk.batch.BodyFields.ANGLE | pymunk.batch.BodyFields.POSITION
               | pymunk.batch.BodyFields.VELOCITY)
"""Per body: its id (int buffer), then angle, position x, y, velocity x, y (float buffer, in this order)."""


class BatchedContactReadout:
    """``ContactRecorder``'s interface, read from pymunk's arbiter buffer once per substep.

    ``end_substep`` appends every cached arbiter of the space to one buffer (an arbiter that did not touch
    in this substep reports zero impulse) and remembers where the substep ends; ``element_forces`` and
    ``peak_force_uN`` tally the whole control step in one pass.
    """

    def __init__(self, space_of, with_points: bool = False, canonical_order: bool = True) -> None:
        self._space_of = space_of
        self._canonical_order = canonical_order
        self._fields = ARBITER_POINT_FIELDS if with_points else ARBITER_FIELDS
        self._floats = 6 if with_points else 2
        self._buffer = pymunk.batch.Buffer()
        self._element_of_body: dict[int, int] = {}
        self._lookup: tuple[np.ndarray, np.ndarray] | None = None  # (sorted body ids, their elements)
        self._substep_ends = [0]
        """Buffer rows before the first substep and after each [arbiters]."""
        self._substep_dt_s: list[float] = []
        self._tally: tuple[np.ndarray, float] | None = None

    def register(self, body_id: int, element: int) -> None:
        """Body ``body_id`` is wire element ``element``.

        pymunk's body ids are addresses: a body pulled out and freed may lend its id to the next one, which
        then takes over the mapping (the callbacks' element index goes the same way).
        """
        self._element_of_body[body_id] = element
        self._lookup = None

    def start_step(self) -> None:
        self._buffer.clear()
        self._substep_ends = [0]
        self._substep_dt_s = []
        self._tally = None

    def start_substep(self) -> None:
        pass

    def end_substep(self, dt_s: float) -> None:
        pymunk.batch.get_space_arbiters(self._space_of(), self._fields, self._buffer)
        self._substep_ends.append(self._buffer._float_arr.num // self._floats)
        self._substep_dt_s.append(dt_s)

    @property
    def peak_force_uN(self) -> float:
        """Largest total wall force of a substep in the current control step [uN]."""
        return self._tallied()[1]

    def element_forces(self, control_dt_s: float, n_elements: int) -> tuple[np.ndarray, np.ndarray]:
        """As ``ContactRecorder.element_forces``: touched element indices and their mean forces [uN]."""
        impulse = self._tallied()[0]
        merged = impulse[:n_elements].copy()
        if len(impulse) > n_elements and n_elements > 0:  # elements pulled out during the step
            for extra in impulse[n_elements:]:
                merged[n_elements - 1] += extra
        touched = np.flatnonzero(merged > 0)
        return touched, merged[touched] / control_dt_s

    def _tallied(self) -> tuple[np.ndarray, float]:
        if self._tally is None:
            self._tally = self._tally_step()
        return self._tally

    def _tally_step(self) -> tuple[np.ndarray, float]:
        """(impulse per element index [uN s], peak substep force [uN]) of the buffered control step."""
        n = self._substep_ends[-1]
        if n == 0:
            return np.zeros(0), 0.0
        ids, elements = self._element_lookup()
        bodies = np.frombuffer(self._buffer.int_buf(), dtype=np.uintp).reshape(-1, 2)[:n]
        floats = np.frombuffer(self._buffer.float_buf(), dtype=np.float64).reshape(-1, self._floats)[:n]
        magnitude = np.hypot(floats[:, 0], floats[:, 1])
        # every arbiter pairs a wire element with the space's static body: the sum less that id is the element's
        wire_body = bodies[:, 0] + bodies[:, 1] - np.uintp(self._space_of().static_body.id)
        element = elements[np.searchsorted(ids, wire_body)]
        substep = np.repeat(np.arange(len(self._substep_dt_s)), np.diff(self._substep_ends))
        # pymunk's arbiter hash set is keyed by shape addresses, so its order (and the rounding of sums in it)
        # changes from process to process: sum in a canonical order instead (substep, element, magnitude)
        if self._canonical_order:
            canonical = np.lexsort((magnitude, element, substep))
            bodies, floats, magnitude = bodies[canonical], floats[canonical], magnitude[canonical]
            element, substep = element[canonical], substep[canonical]
        forces = np.bincount(substep, weights=magnitude, minlength=len(self._substep_dt_s)) / np.asarray(self._substep_dt_s)
        peak = float(forces.max()) if np.isfinite(forces).all() else math.nan
        if self._floats == 6:
            self._wall_points = self._last_wall_points(bodies, floats, magnitude, element)
        return np.bincount(element, weights=magnitude), peak

    def _last_wall_points(self, bodies, floats, magnitude, element) -> dict[int, np.ndarray]:
        """Per element that touched: the wall-side point of its last contact in the step [mm] (in the
        canonical order: its strongest contact of the last substep it touched in)."""
        touching = np.flatnonzero(magnitude > 0)[::-1]  # last first
        elements, first = np.unique(element[touching], return_index=True)
        rows = touching[first]
        on_a = bodies[rows, 0] == np.uintp(self._space_of().static_body.id)
        points = np.where(on_a[:, None], floats[rows, 2:4], floats[rows, 4:6])
        return dict(zip(elements.tolist(), points))

    def wall_points(self, indices: np.ndarray, n_elements: int) -> np.ndarray:
        """(K, 2) the last contact's wall point of each element in ``indices`` (merged as ``element_forces``)."""
        self._tallied()
        points = []
        for index in indices.tolist():
            candidates = [i for i in self._wall_points if min(i, n_elements - 1) == index]
            points.append(self._wall_points[max(candidates)])
        return np.array(points, dtype=float).reshape(-1, 2)

    def _element_lookup(self) -> tuple[np.ndarray, np.ndarray]:
        if self._lookup is None:
            ids = np.fromiter(self._element_of_body, dtype=np.uintp, count=len(self._element_of_body))
            order = np.argsort(ids)
            elements = np.fromiter(self._element_of_body.values(), dtype=np.intp, count=len(ids))
            self._lookup = ids[order], elements[order]
        return self._lookup


class BatchedElementsSim(WireSim):
    """``WireSim`` reading its elements' positions, angles and velocities in one batch copy per state."""

    def reset(self) -> None:
        self._body_buffer = pymunk.batch.Buffer()
        self._state: tuple[np.ndarray, np.ndarray] | None = None  # (ends, velocities) of the current state
        self._element_ids: np.ndarray | None = None  # body ids tip first (2 us per ``body.id``: cached)
        super().reset()

    def _new_element(self, length_mm: float, center: np.ndarray, angle_rad: float) -> pymunk.Body:
        self._element_ids = None
        return super()._new_element(length_mm, center, angle_rad)

    def _pull_element(self) -> None:
        self._element_ids = None
        super()._pull_element()

    def step(self, translation_mm_s: float, rotation_rad_s: float):
        self._state = None
        return super().step(translation_mm_s, rotation_rad_s)

    def _element_ends(self) -> np.ndarray:
        return self._read_elements()[0]

    def _read_elements(self) -> tuple[np.ndarray, np.ndarray]:
        """(ends (n, 2, 2) [mm], velocities (n, 2) [mm/s]) per element, tip first, as ``WireSim`` computes them.

        Each array is made contiguous, as a list of the properties would be, so that numpy's vectorised
        ``cos`` and ``sin`` take the same path and round the same.
        """
        if self._state is None or self._ends is None:  # WireSim drops _ends when the substeps moved the wire
            buffer = self._body_buffer
            buffer.clear()
            pymunk.batch.get_space_bodies(self._space, BODY_FIELDS, buffer)
            ids = np.frombuffer(buffer.int_buf(), dtype=np.uintp)
            rows = np.frombuffer(buffer.float_buf(), dtype=np.float64).reshape(len(ids), 5)[self._element_rows(ids)]
            ang, pos = np.ascontiguousarray(rows[:, 0]), np.ascontiguousarray(rows[:, 1:3])
            half = np.asarray(self._lengths_mm)[:, None] / 2 * np.stack([np.cos(ang), np.sin(ang)], axis=1)
            self._ends = np.stack([pos - half, pos + half], axis=1)
            self._state = self._ends, np.ascontiguousarray(rows[:, 3:5])
        return self._state

    def _element_rows(self, ids: np.ndarray) -> np.ndarray:
        """Row of each element (tip first) in a batch copy whose body ids are ``ids``: pymunk keeps bodies in
        insertion order but fills a removed body's slot with its last one, so rows are found by id."""
        if self._element_ids is None:
            self._element_ids = np.array([body.id for body in self._bodies], dtype=np.uintp)
        order = np.argsort(ids)
        return order[np.searchsorted(ids, self._element_ids, sorter=order)]

    def _failure(self) -> str:
        """``WireSim._failure`` on the batch-read state."""
        ends, vel = self._read_elements()
        if not (np.isfinite(ends).all() and np.isfinite(vel).all()):
            return "not finite"
        if float(np.max(np.hypot(vel[:, 0], vel[:, 1]))) > self.cfg.max_speed_mm_s:
            return "too fast"
        points = ends.reshape(-1, 2)
        if not bool(shapely.contains_xy(self._escape_boundary, points[:, 0], points[:, 1]).all()):
            return "outside the lumen"
        return ""


class BatchedReadoutSim(BatchedElementsSim):
    """``BatchedElementsSim`` with the batched contact readout and no collision callbacks (same solver)."""

    solver_contact_points = False
    canonical_order = True

    def _lay_initial_wire(self) -> None:
        # replaces reset()'s callback recorder
        self._contacts = BatchedContactReadout(lambda: self._space, with_points=self.solver_contact_points,
                                               canonical_order=self.canonical_order)
        super()._lay_initial_wire()

    def _new_element(self, length_mm: float, center: np.ndarray, angle_rad: float) -> pymunk.Body:
        self._handlers = sys.maxsize  # register no post-solve callback
        body = super()._new_element(length_mm, center, angle_rad)
        self._contacts.register(body.id, len(self._bodies))
        return body


class HashOrderReadoutSim(BatchedReadoutSim):
    """``BatchedReadoutSim`` summing in pymunk's hash-set order: shows why the canonical order is needed."""

    canonical_order = False


class ArbiterPointsSim(BatchedReadoutSim):
    """``BatchedReadoutSim`` whose contact points are the solver's own (the wall-side point of each touching
    element's last contact in the step) instead of a nearest-point query at the end of the step."""

    solver_contact_points = True

    def _contact_points(self, indices: np.ndarray) -> np.ndarray:
        if len(indices) == 0 or self._failed:
            return np.zeros((0, 2))
        return self._contacts.wall_points(indices, len(self._bodies))


class NoReadoutSim(WireSim):
    """``WireSim`` without any contact readout: the same physics, zero forces (the cost floor)."""

    def _new_element(self, length_mm: float, center: np.ndarray, angle_rad: float) -> pymunk.Body:
        self._handlers = sys.maxsize
        return super()._new_element(length_mm, center, angle_rad)


SIMS = {"today": WireSim, "batched_elements": BatchedElementsSim, "batched_elements_and_contacts": BatchedReadoutSim,
        "batched_with_solver_contact_points": ArbiterPointsSim, "no_contact_readout": NoReadoutSim}
"""The variants, timed in this order in every round."""
DIGESTED_SIMS = {**SIMS, "hash_order_contacts": HashOrderReadoutSim}
"""The variants whose readout digest is compared across processes: the timed ones and the hash-set order."""


def make_env(params, readout: str) -> AorticArchEnv:
    env = AorticArchEnv(params=params)
    env.sim = DIGESTED_SIMS[readout](Vessel.from_arch(env.arch), params.sim)
    return env


def relative_difference(a: float, b: float) -> float:
    return abs(a - b) / max(abs(a), abs(b)) if max(abs(a), abs(b)) > 0 else 0.0


def agreement(params, variant: str, seeds: list[int]) -> dict[str, float | int | bool]:
    """Lock-step rollouts: today's sim driven by the heuristic, ``variant`` by the same actions."""
    reference, other = make_env(params, "today"), make_env(params, variant)
    steps = contact_steps = same_forces = 0
    wire_identical = touched_identical = no_sim_error = True
    total_diff = peak_diff = element_diff = 0.0
    point_distances: list[float] = []
    same_valve = 0
    for seed in seeds:
        reference.reset(seed=seed)
        other.reset(seed=seed)
        controller = HeuristicController(reference)
        for _ in range(params.env.max_episode_steps):
            action = controller.act()
            _, _, done_a, cut_a, _ = reference.step(action)
            _, _, done_b, cut_b, _ = other.step(action)
            a, b = reference.last_step_result, other.last_step_result
            steps += 1
            contact_steps += a.contact_force_uN > 0
            wire_identical &= bool(np.array_equal(reference.sim.wire_points, other.sim.wire_points))
            no_sim_error &= not (a.sim_error or b.sim_error)
            same_forces += bool(a.contact_force_uN == b.contact_force_uN
                                and a.peak_contact_force_uN == b.peak_contact_force_uN
                                and np.array_equal(a.contact_forces_uN, b.contact_forces_uN))
            total_diff = max(total_diff, relative_difference(a.contact_force_uN, b.contact_force_uN))
            peak_diff = max(peak_diff, relative_difference(a.peak_contact_force_uN, b.peak_contact_force_uN))
            same_valve += a.valve_contact == b.valve_contact
            if a.contact_points_mm.shape == b.contact_points_mm.shape and len(a.contact_points_mm):
                point_distances.extend(np.hypot(*(a.contact_points_mm - b.contact_points_mm).T).tolist())
            if np.array_equal(a.contact_points_mm, b.contact_points_mm) and a.valve_contact == b.valve_contact:
                if len(a.contact_forces_uN):
                    element_diff = max(element_diff, float(np.max(
                        np.abs(a.contact_forces_uN - b.contact_forces_uN) / a.contact_forces_uN)))
            else:
                touched_identical = False
            wire_identical &= (done_a, cut_a) == (done_b, cut_b)
            if done_a or cut_a or done_b or cut_b:
                break
    return {
        "steps": steps, "contact_steps": contact_steps,
        "wire_points_bit_identical": wire_identical,
        "contact_points_and_valve_identical": touched_identical,
        "steps_with_bit_identical_forces": same_forces, "no_sim_error": no_sim_error,
        "max_relative_difference_total_force": total_diff, "max_relative_difference_peak_force": peak_diff,
        "max_relative_difference_element_force": element_diff,
        "contact_point_distance_mm_median_p95_max": [
            round(float(q), 3) for q in np.quantile(point_distances, [0.5, 0.95, 1.0])] if point_distances else None,
        "steps_with_the_same_valve_contact": same_valve,
    }


def readout_digest(params, variant: str, seeds: list[int]) -> str:
    """sha256 over every step's forces, contact points and valve flag of heuristic episodes on ``variant``."""
    env, digest = make_env(params, variant), hashlib.sha256()
    for seed in seeds:
        env.reset(seed=seed)
        controller = HeuristicController(env)
        for _ in range(params.env.max_episode_steps):
            _, _, terminated, truncated, _ = env.step(controller.act())
            r = env.last_step_result
            for values in ([r.contact_force_uN, r.peak_contact_force_uN, r.valve_contact], r.contact_forces_uN,
                           r.contact_points_mm, env.sim.wire_points):
                digest.update(np.ascontiguousarray(values, dtype=np.float64).tobytes())
            if terminated or truncated:
                break
    return digest.hexdigest()


def determinism(args: argparse.Namespace) -> dict[str, bool]:
    """Whether two fresh processes (other addresses) give every variant the same readout digest."""
    def digest(variant: str) -> str:
        command = [sys.executable, __file__, "--params", args.params, "--episodes", str(args.episodes),
                   "--digest", variant]
        return subprocess.run(command, check=True, capture_output=True, text=True).stdout.strip()
    return {name: digest(name) == digest(name) for name in DIGESTED_SIMS}


def timed_episode(env: AorticArchEnv, seed: int, max_steps: int) -> tuple[int, float]:
    """(control steps, seconds inside ``env.step``) of one heuristic episode."""
    env.reset(seed=seed)
    controller = HeuristicController(env)
    seconds, steps = 0.0, 0
    for _ in range(max_steps):
        action = controller.act()
        start = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(action)
        seconds += time.perf_counter() - start
        steps += 1
        if terminated or truncated:
            break
    return steps, seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=5, help="alternated timing rounds per variant")
    parser.add_argument("--digest", choices=DIGESTED_SIMS, help="print the readout digest of one variant and stop")
    args = parser.parse_args()
    params = load_params(args.params)
    seeds = list(range(args.episodes))
    if args.digest:
        print(readout_digest(params, args.digest, seeds))
        return
    same_in_two_processes = determinism(args)
    checked = {name: agreement(params, name, seeds) for name in SIMS if name not in ("today", "no_contact_readout")}
    envs = {name: make_env(params, name) for name in SIMS}
    steps = {name: 0 for name in SIMS}
    seconds = {name: [0.0] * args.repeats for name in SIMS}
    episode_ratios: dict[str, list[float]] = {name: [] for name in SIMS if name != "today"}
    for repeat in range(args.repeats):
        for seed in seeds:  # every variant runs each episode back to back: the machine's drift cancels in ratios
            timed = {name: timed_episode(env, seed, params.env.max_episode_steps) for name, env in envs.items()}
            for name, (n, s) in timed.items():
                steps[name] += n
                seconds[name][repeat] += s
                if name != "today":
                    episode_ratios[name].append(timed["today"][1] / s)
    per_repeat = {name: [steps[name] / args.repeats / s for s in values] for name, values in seconds.items()}
    median = {name: statistics.median(values) for name, values in per_repeat.items()}
    total_speed = {name: steps[name] / sum(values) for name, values in seconds.items()}
    print(json.dumps({
        "episodes": args.episodes,
        "agreement_with_today": checked,
        "same_readout_in_two_processes": same_in_two_processes,
        "control_steps_per_s": {name: round(value, 1) for name, value in median.items()},
        "control_steps_per_s_rounds": {name: [round(v, 1) for v in values] for name, values in per_repeat.items()},
        "control_steps_per_s_over_all_rounds": {name: round(value, 1) for name, value in total_speed.items()},
        "speed_ratio_to_today": {name: round(value / total_speed["today"], 3) for name, value in total_speed.items()},
        "speed_ratio_to_today_per_episode_quartiles": {
            name: [round(q, 3) for q in statistics.quantiles(values, n=4)] for name, values in episode_ratios.items()},
        "substeps": params.sim.substeps,
        "pymunk": pymunk.version,
    }, indent=1))


if __name__ == "__main__":
    main()
