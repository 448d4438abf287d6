"""The scene: what the user describes and what a stage reads back as data, before any physics.

The scene config (`specs`: the `Scene` dataclasses; `config`: YAML → `Scene` in the dialect of
`strict_yaml`, every setting checked by `checks`), the built-in assets and URDF handling
(`assets/`), user geometry made loadable (`bodies`: URDF or mesh → the URDF PyBullet loads;
`meshes`, `mesh_distance`, `mesh_flat_regions`, `decomposition`), the frames table (`frames`) and
the planner names a config may give (`planner_names`). Imports only the base modules (errors,
files).
"""
