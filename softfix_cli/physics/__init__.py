"""The physics: PyBullet worlds and what is computed in them or about them.

Configurations ξ as arrays and their interpolation (`configuration`), forward kinematics
(`kinematics`), gravitational and elastic energy (`energy`), PyBullet imported quietly
(`bullet`), a scene loaded into PyBullet and checked to be physics (`loading`, the object's chain
read by `body_chain`), the world of a process with its collision checks (`world`), starts in
resting contact (`start`), stepping the world (`motion`) and whether a simulation is physical
(`health`). Imports only the scene and the base modules.
"""
