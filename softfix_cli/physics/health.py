"""Is this simulation physics? Checks before the drop, at every time step and at every recorded frame.

Before: a torsion spring integrated explicitly is stable only while its swing is slow against
the time step, ω dt ≲ 1 with ω = √(k / I) for the joint's stiffness k and the child link's
moment of inertia I about the joint (`check_stiffness`). During: a falling object's mechanical
energy (potential + elastic + kinetic) can only fall when nothing but fixed obstacles does work
on it; an object never moves faster than falling from its start height explains; a resting
contact is millimetres deep, not centimetres; joints stay near their limits (`Health.frame`).
A failed check stops the simulation with an error naming the frame and the likely cause.

Between frames, every time step: an object never passes through an obstacle (`Health.step`).
PyBullet moves the object along a straight line in a step (position and joints linear, the
rotation at a constant rate: what `configuration.interpolate` gives) and looks for contacts only
at its end, so a step long against the object's speed can carry it through a wall untouched
(tunnelling: a box dropped onto a bowl at 1000 m/s² falls through it and on for ever). A step
from a state clear of every obstacle is swept exactly: conservative advancement (no point of the
object moves further than its clearance, `World.clearance`) finds where along the step it first
touches an obstacle, if it does; from there on the step is sampled at most `tolerance / 2` apart
in point displacement. A penetration depth changes by no more than the points move, so the
sampled deepest is within `tolerance / 4` of the true one; a step whose sampled deepest exceeds
the depth at its end (or 0) by more than the tolerance went into an obstacle and out again (an
impact ends inside or on what it hit). The tolerance here is the collision tolerance, at least
`SWEEP_DEPTH`. A step whose points move at most the tolerance cannot do that and is not swept;
one that starts in contact is PyBullet's contact handling, whose depth the frame checks watch.
An object that falls past every obstacle without touching one (off a hook, beside a cup) is
physics and is not refused; the first frame that finds it below every obstacle says so, once.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from ..errors import SoftfixError
from ..scene.specs import Scene
from .bullet import pb
from .configuration import JOINTS, POSITION, QUATERNION, interpolate, rotation_angle
from .world import World

log = logging.getLogger("softfix")


class SimulationError(SoftfixError):
    """A simulation that left physics behind (it diverged, or let the object through a wall)."""


#: The largest ω dt an explicitly integrated spring may have.
MAX_SWING = 1.0
#: Energy the simulation may gain (J) beyond rounding: a fraction of the start energy, plus this.
ENERGY_SLACK = 0.05
#: How far (rad) a joint may overshoot its limit in a simulated frame (PyBullet's limits are soft).
JOINT_SLACK = 0.2
#: The least depth (m) into an obstacle and out again within a step that counts as passing
#: through it: the collision tolerance, but at least this (a tolerance of 0 is allowed).
SWEEP_DEPTH = 1e-3
#: Conservative-advancement moves per step before the rest of the step is sampled instead (an
#: object grazing a surface closes its clearance only slowly).
MAX_ADVANCES = 100


def check_stiffness(world: World, scene: Scene) -> None:
    """SimulationError when a spring is too stiff for the time step (see the module docstring)."""
    dt = scene.simulate.time_step
    for dof, joint in enumerate(world.dof_joints):
        k = float(world.energy.stiffness[dof])
        if k <= 0:
            continue
        mass, _, inertia, offset, *_ = pb.getDynamicsInfo(world.body, joint, physicsClientId=world.client)
        moment = max(min(inertia) + mass * float(np.dot(offset, offset)), 1e-12)
        omega = math.sqrt(k / moment)
        if omega * dt > MAX_SWING:
            raise SimulationError(
                f"object.stiffness = {k:g} N·m/rad is too stiff for simulate.time_step = {dt:g} s: the "
                f"spring of joint {dof} swings at {omega:.3g} rad/s; use a time step below "
                f"{MAX_SWING / omega:.2g} s or a softer spring"
            )


def speed_limit(gravity: float, height: float, radius: float) -> float:
    """The fastest (m/s) an object of `radius` m whose centre starts `height` m above the lowest
    obstacle may move: falling the whole height (and its size, and a metre), three times over and
    10 m/s more for being flung by a moving obstacle."""
    drop = max(height, 0.0) + 2 * radius + 1.0
    return 3.0 * math.sqrt(2 * max(gravity, 1e-9) * drop) + 10.0


def energy_limit(start: float) -> float:
    """The most mechanical energy (J) an object that started with `start` J may have when nothing
    but fixed obstacles does work on it: the start plus `ENERGY_SLACK` of it (and of 1 J)."""
    return start + ENERGY_SLACK * (abs(start) + 1.0)


class Health:
    """Watches one drop simulation frame by frame."""

    def __init__(self, world: World, scene: Scene, moving_obstacles: bool) -> None:
        self.world, self.scene = world, scene
        self.moving = moving_obstacles  # scripted obstacles do work: no energy check then
        start = world.start_configuration()
        self.energy0 = self.mechanical()
        lowest = world.obstacle_aabb()[0][2] if world.obstacles else start[2]
        self.radius = world.object_radius()
        self.fallen = False
        self.max_speed = speed_limit(scene.gravity, start[2] - lowest, self.radius)
        self.previous = world.get_configuration()
        self.time_step = scene.simulate.time_step
        self._probe: World | None = None

    @property
    def probe(self) -> World:
        """The world the steps are swept in, loaded on first use: one of its own, as placing the
        simulated object would reset its velocities."""
        if self._probe is None:
            self._probe = World(self.scene, tolerance=self.world.tolerance)
        return self._probe

    def close(self) -> None:
        """Disconnect the sweeping world (if one was loaded)."""
        if self._probe is not None:
            self._probe.close()
            self._probe = None

    def mechanical(self) -> float:
        """Potential + elastic + (a lower bound on the) kinetic energy of the object now, J."""
        w, c = self.world, self.world.client
        config = w.get_configuration()
        energy = float(w.energy.total(config[None])[0])
        links = [-1, *range(pb.getNumJoints(w.body, physicsClientId=c))]
        for link in links:
            mass, _, inertia, *_ = pb.getDynamicsInfo(w.body, link, physicsClientId=c)
            if link < 0:
                v, omega = pb.getBaseVelocity(w.body, physicsClientId=c)
            else:
                state = pb.getLinkState(w.body, link, computeLinkVelocity=1, physicsClientId=c)
                v, omega = state[6], state[7]
            energy += 0.5 * mass * float(np.dot(v, v)) + 0.5 * min(inertia) * float(np.dot(omega, omega))
        return energy

    def frame(self, number: int, time: float) -> None:
        """SimulationError if recorded frame `number` (at `time` s) is not physics."""
        w, c = self.world, self.world.client
        at = f"frame {number} (t = {time:.3f} s)"
        speed = float(np.linalg.norm(pb.getBaseVelocity(w.body, physicsClientId=c)[0]))
        if not math.isfinite(speed) or speed > self.max_speed:
            raise SimulationError(
                f"{at}: the object moves at {speed:.3g} m/s, faster than anything in the scene explains "
                f"(< {self.max_speed:.3g} m/s): the simulation diverged — check the masses and inertias, "
                "object.stiffness and simulate.time_step"
            )
        energy = self.mechanical()
        if not self.moving and energy > energy_limit(self.energy0):
            raise SimulationError(
                f"{at}: the object's energy grew from {self.energy0:.4g} J to {energy:.4g} J with no work "
                "done on it: the simulation diverged — use a shorter simulate.time_step or a softer spring"
            )
        config = w.get_configuration()
        joints = config[7:]
        over = np.maximum(w.chain.lower - joints, joints - w.chain.upper)
        if over.size and float(np.max(over)) > JOINT_SLACK:
            j = int(np.argmax(over))
            raise SimulationError(
                f"{at}: joint {j} is at {joints[j]:.3g} rad, {over[j]:.2g} rad beyond its limit: the "
                "simulation could not hold it — use a shorter simulate.time_step"
            )
        if not self.fallen and w.obstacles:
            top, lowest = config[2] + self.radius, float(w.obstacle_aabb()[0][2])
            if top < lowest:  # (physics, not an error: it may have slid off; said once)
                self.fallen = True
                log.warning("%s: the object is below every obstacle (its top at most z = %.3g m, their "
                            "lowest point z = %.3g m): it fell off or through them, and its escape energy is "
                            "0 J", at, top, lowest)  # fmt: skip
        deepest = max((p.depth for p in w.penetrations_now()), default=0.0)
        if deepest > self.scene.analyze.max_start_correction:
            raise SimulationError(
                f"{at}: the object is {deepest:.3g} m inside an obstacle, deeper than a resting contact "
                f"(analyze.max_start_correction = {self.scene.analyze.max_start_correction:g} m): the "
                "simulation let it through — use a shorter simulate.time_step or lighter masses"
            )

    def step(self, number: int, time: float) -> None:
        """SimulationError if the time step that just ended at `time` s (on the way to recorded
        frame `number`) carried the object through an obstacle (see the module docstring)."""
        a, b = self.previous, self.world.get_configuration()
        self.previous = b
        tolerance = max(self.world.tolerance, SWEEP_DEPTH)
        # Per unit of the step's fraction, no point moves further than this (m; sin x <= x).
        reach = self.probe.reach()
        rate = float(np.linalg.norm(b[POSITION] - a[POSITION]) + reach.joints @ np.abs(b[JOINTS] - a[JOINTS]))
        rate += 2.0 * reach.base * float(rotation_angle(a[QUATERNION], b[QUATERNION]))
        if rate <= tolerance:
            return
        probe = self.probe
        if self.moving:
            probe.set_obstacles(self.world.obstacle_configurations())
        fraction, advances = 0.0, 0
        while fraction < 1.0:
            clear = probe.clearance(interpolate(a, b, np.array([fraction]))[0], rate * (1.0 - fraction),
                                    include_self=False)  # fmt: skip
            advances += 1
            if clear <= tolerance / 2 or advances > MAX_ADVANCES:  # (touching, or grazing: sampled below)
                break
            fraction += clear / rate
        else:
            return  # (the whole step is clear of every obstacle)
        if fraction == 0.0:
            return  # (it starts in contact)
        n = math.ceil((1.0 - fraction) * rate / (tolerance / 2))
        depths = [
            probe.deepest(c) for c in interpolate(a, b, fraction + (1.0 - fraction) * np.arange(n + 1) / n)
        ]
        k = int(np.argmax([d for d, _ in depths]))
        (deepest, obstacle), end = depths[k], depths[-1][0]
        if deepest > end + tolerance:
            at = self.time_step * (fraction + (1.0 - fraction) * k / n)
            raise SimulationError(
                f"between frames {number - 1} and {number}, at t = {time - self.time_step + at:.4f} s: the "
                f"object went {deepest:.3g} m into obstacle '{obstacle}' and out again within one time "
                f"step: it passed through it (its points moved up to {rate:.3g} m in one step of "
                f"simulate.time_step = {self.time_step:g} s, at gravity = {self.scene.gravity:g} m/s²) — "
                "the time step is too long for motion this fast; use one of at most "
                f"{self.time_step * deepest / rate:.2g} s"
            )
