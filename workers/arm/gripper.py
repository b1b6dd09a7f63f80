"""The PR2 parallel gripper's dimensions, shared by the simulator's model and the behaviour primitives."""

FINGER_STROKE_M = 0.045  # travel of each finger from closed; the gap opens to twice this
GRIPPER_MAX_WIDTH_M = 2 * FINGER_STROKE_M

__all__ = ["FINGER_STROKE_M", "GRIPPER_MAX_WIDTH_M"]
