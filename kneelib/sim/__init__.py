"""PyBullet simulations of the papers' experiments (DESIGN §6).

The gravity-compensation experiment of Omrčen & Nemec (2002, section 1.2) in a few lines::

    from kneelib.sim import make_world, build_arm, run_payload_procedure
    with make_world() as world:
        arm = build_arm(world)                 # PUMA-560-like arm, wrist sensor, 1.2 kg gripper
        run = run_payload_procedure(arm)       # move, read, identify
    run.payload.mass, run.payload.com

Modules: ``world`` (one headless client per experiment), ``arm`` (URDF from the DH table), ``kinematics``,
``ft_sensor`` (frame, sign, offset and noise of the wrist sensor), ``motion`` (static poses and readings),
``payload_procedure`` (the paper's automatic procedure), ``scene`` (link geometry for 3-D drawings); the knee
experiment: ``knee_rig`` (the femur in the gripper, the knee's wrench applied every step), ``knee_control`` (Fujie's
hybrid force/position control in the knee frame), ``knee_protocol`` (the paper's steps 1-4 and a whole run),
``knee_data`` (the ten recorded runs; their summaries and the gain study are in :mod:`kneelib.studies`); ``robots`` and
``rehab`` (the dual-arm rehabilitation cell of Part II).
"""

from kneelib.sim.arm import Arm, ArmSpec, arm_urdf, build_arm, load_arm, payload_truth
from kneelib.sim.ft_sensor import IDEAL, SensorModel, attach_ft_sensor
from kneelib.sim.world import World, make_world

from kneelib.sim.motion import StaticReading, move_sensor_to, pose_and_read, read_static
from kneelib.sim.payload_procedure import (
    PayloadRun, compensated_readings, default_orientations, paper_orientations, run_payload_procedure)
from kneelib.sim.scene import scene_geometry

__all__ = [
    "Arm", "ArmSpec", "IDEAL", "PayloadRun", "SensorModel", "StaticReading", "World", "arm_urdf", "attach_ft_sensor",
    "build_arm", "compensated_readings", "default_orientations", "load_arm", "make_world", "move_sensor_to",
    "paper_orientations", "payload_truth", "pose_and_read", "read_static", "run_payload_procedure", "scene_geometry",
]
