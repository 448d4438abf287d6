"""A run directory and the work stored in it as it is done.

The run directory's files and Parquet tables with their metadata (`rundir`), the task types an
analysis and its store share (`tasks`), per-task result files found again on resume
(`taskstore`) and running tasks in worker processes or on a cluster (`execution`). Imports only
planning, physics, the scene and the base modules.
"""
