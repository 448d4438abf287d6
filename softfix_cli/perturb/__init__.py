"""The physical cross-check (`softfix perturb`): kick the object out of a frame's configuration
with random kicks of given kinetic energy (`kick`), simulate each trial until it escapes or
settles (`trial`), judge the trials against the stored bound (`crosscheck`), and the stage that
runs them as tasks and writes perturb.parquet (`perturb`). Imports only the stages and the layers
below them.
"""
