"""One PyBullet world per experiment: headless, fixed time step, explicit solver settings, never real time.

DESIGN §6: every experiment or test builds its own ``BulletClient(connection_mode=pybullet.DIRECT)``, so runs do not
share state, and the same commands give the same numbers. The joint-feedback mode of the force/torque sensors is a
setting of the whole physics world; it is fixed here, once, to :data:`JOINT_FEEDBACK_MODE` and the sensor model
(:mod:`kneelib.sim.ft_sensor`) relies on it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import pybullet
from pybullet_utils import bullet_client

G = 9.81
# A static reaction wrench carries a bias that shrinks with the step squared: 3e-4 N (of 13 N) at 1/500 s,
# 8e-5 N at 1/1000 s, well below a real sensor's noise either way.
TIME_STEP = 1.0 / 1000.0
SOLVER_ITERATIONS = 100
# Inner iterations of the joint-motor (non-contact) constraints. With PyBullet's default of 1 the stiff position
# servos of the arm fall into a two-step chatter in some poses (joint speeds +-4e-4 rad/s for ever, sensor error
# 0.04 N); 30 makes every pose tried settle within a few steps.
INNER_ITERATIONS = 30
# Reaction wrenches of fixed joints in the child link's inertial frame, torque about the joint origin (not about
# the child's centre of mass, PyBullet's default). See kneelib.sim.ft_sensor for the frame and sign.
JOINT_FEEDBACK_MODE = pybullet.JOINT_FEEDBACK_IN_JOINT_FRAME


@dataclass
class World:
    """A headless PyBullet world: the client and the settings it was made with.

    ``client`` is a :class:`pybullet_utils.bullet_client.BulletClient`; ``time_step`` (s) and
    ``solver_iterations`` are fixed for the world's life; ``g`` (m/s²) is the magnitude of gravity (0, 0, -g).
    Make one with :func:`make_world`; time advances only through :meth:`step`, and leaving the ``with`` block
    disconnects the client.

    >>> with make_world(time_step=0.01) as world:
    ...     ball = world.client.createMultiBody(baseMass=1.0, basePosition=[0.0, 0.0, 1.0])
    ...     world.step(10)                                      # 10 steps of 0.01 s: 0.1 s of free fall
    ...     z = world.client.getBasePositionAndOrientation(ball)[0][2]
    >>> round(z, 3)                                             # fallen about g t²/2 = 4.9 cm
    0.946
    >>> world.client is None                                    # closed on leaving the block
    True
    """

    client: bullet_client.BulletClient
    time_step: float
    solver_iterations: int
    inner_iterations: int
    g: float

    def step(self, n=1):
        """Advance the simulation by ``n`` fixed time steps."""
        for _ in range(int(n)):
            self.client.stepSimulation()

    def close(self):
        """Disconnect the client; the world cannot be used afterwards."""
        if self.client is not None:
            self.client.disconnect()
            self.client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def make_world(*, time_step=TIME_STEP, solver_iterations=SOLVER_ITERATIONS, inner_iterations=INNER_ITERATIONS, g=G):
    """A new headless world with gravity (0, 0, -g), a fixed step and deterministic settings.

    Parameters: ``time_step`` (s, > 0), ``solver_iterations`` (>= 1) and ``inner_iterations`` (>= 1, for the joint
    motors) of the constraint solver, ``g`` (m/s², > 0).
    Real-time simulation is off: time advances only through :meth:`World.step`.

    >>> with make_world() as world:
    ...     world.client.getPhysicsEngineParameters()["gravityAccelerationZ"]
    -9.81
    """
    if not (np.isfinite(time_step) and 0 < time_step <= 0.05):
        raise ValueError(f"time_step must be in (0, 0.05] s, got {time_step!r}; 1/1000 s suits the arm models")
    if int(solver_iterations) < 1 or int(inner_iterations) < 1:
        raise ValueError(f"solver_iterations and inner_iterations must be >= 1, got {solver_iterations!r}, "
                         f"{inner_iterations!r}")
    if not (np.isfinite(g) and g > 0):
        raise ValueError(f"g must be a positive finite acceleration in m/s², got {g!r}")
    client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
    client.resetSimulation()
    client.setGravity(0.0, 0.0, -float(g))
    client.setRealTimeSimulation(0)
    client.setPhysicsEngineParameter(
        fixedTimeStep=float(time_step),
        numSubSteps=0,
        numSolverIterations=int(solver_iterations),
        numNonContactInnerIterations=int(inner_iterations),
        deterministicOverlappingPairs=1,
        jointFeedbackMode=JOINT_FEEDBACK_MODE,
    )
    return World(client, float(time_step), int(solver_iterations), int(inner_iterations), float(g))


def fast_mode():
    """True when the environment asks for short simulations (``KNEELIB_FAST=1``, as the tests set it).

    >>> isinstance(fast_mode(), bool)
    True
    """
    return os.environ.get("KNEELIB_FAST", "0") not in ("", "0", "false", "False")
