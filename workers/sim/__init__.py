"""The SAPIEN PR2 simulator worker (issue 3, in progress).

Done so far: the PR2 model (`pr2_model`: example-robot-data's URDF prepared for SAPIEN, with the Kinect mount and
box collisions) and its loading into a scene (`robot`: fixed base, joint drives, self-collision masked).
"""
