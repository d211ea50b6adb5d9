"""The arm's kinematics in two independent formulations: Table 1's Denavit-Hartenberg
chain (dh.py) and the URDF's joint tree as a state publisher reads it (urdf_tree.py).
The tests check that they, and Pinocchio's model, agree."""

from .dh import dh_frames, dh_offset, dh_transform, homogeneous, rot_x, rot_z  # noqa: F401
