"""The upper limb of Szigeti, Herke & Tóth (2020): arm model and orthoses, anatomical angles, reconstruction.

``model``: patients (de Leva 1996), forward kinematics, orthosis transforms, ideal robot data, movements;
``angles``: ISB joint angles (Wu et al. 2005) with gimbal-lock handling; ``reconstruct``: the arm from the robots'
lines (DESIGN §5), by the paper's minimal system (``paper``) or least squares; ``frames``: the arm from the full
TCP frames, joint centres fixed in the frames, a shoulder per recording (``reconstruct_arm_from_frames``); ``solver``: the weighted Gauss-Newton, robust losses and the
goodness-of-fit test the models share; ``common``: the result type and the verdict (status "ok" | "weak" |
"ambiguous" | "misfit"); ``streaming``: the O(1)-per-pose estimator for 500 Hz streams; ``uncertainty``: the
Cramér-Rao bound of the lines reconstruction and its companion for slow noise (orthosis slack).
"""

from kneelib.limb.angles import (
    JointAngles,
    angles_from_rotation,
    arm_angles,
    elbow_angles,
    rotation_from_angles,
    shoulder_angles,
    wrist_angles,
)
from kneelib.limb.model import (
    JOINT_NAMES,
    MOVEMENTS,
    PATIENTS,
    SAMPLE_RATE,
    THORAX_IN_WORLD,
    Anthropometry,
    ArmModel,
    ArmTruth,
    Measurements,
    Movement,
    Orthosis,
    default_orthoses,
    ideal_measurements,
    movement,
    orthosis_point_and_direction,
    orthosis_pose,
    patient,
    planar_ideal_measurements,
    planar_joint_centres,
    random_joint_angles,
    segment_frames_from_tcp,
    spatial_from_planar,
    tcp_pose_from_segment,
    tcp_poses,
)
from kneelib.limb.common import ArmReconstruction
from kneelib.limb.frames import bootstrap_bias, frames_crb, reconstruct_arm_from_frames
from kneelib.limb.reconstruct import LinesOptions, reconstruct_arm
from kneelib.limb.streaming import StreamingArmEstimator, settling
from kneelib.limb.uncertainty import arm_crb, arm_slow_bound
