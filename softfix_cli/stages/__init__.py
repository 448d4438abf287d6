"""The pipeline's stages, one module each: `simulate` (a drop in PyBullet → frames),
`replay` (poses recorded elsewhere → frames), `analyze` (frames × planners × runs → escape
energies), `verify` (every stored escape path re-checked) and `validation` (the planners against
closed-form truths). Imports only runs, planning, physics, the scene and the base modules.
"""
