"""Names of the rig's MuJoCo elements, shared by the builder and the backends."""

from __future__ import annotations


class RigNames:
    """Element names in the compiled model."""

    ARM_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))
    ARM_ACTUATORS = tuple(f"panda_motor{i}" for i in range(1, 8))
    LINK0 = "panda_link0"
    LINK7 = "panda_link7"
    FLANGE_SITE = "flange"
    EE_SITE = "ee"
    HAND = "panda_hand"
    FINGERS = ("panda_leftfinger", "panda_rightfinger")
    FINGER_JOINTS = ("panda_finger_joint1", "panda_finger_joint2")
    GRIPPER_ACTUATOR = "panda_gripper"
    FT_SITE = "ft_sensor"
    TEACH_HANDLE_SITE = "teach_handle"
    CAMERA = "wrist_camera"
    #: A fixed camera on the scene, as a person beside the table sees it (trial figures).
    SCENE_CAMERA = "scene_camera"
    TABLE = "table"

    #: Collision bits: the world (table, mechanisms), the arm links, the hand.
    BIT_WORLD = 1
    BIT_ARM = 2
    BIT_HAND = 4
