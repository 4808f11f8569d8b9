"""Execution: chunks of independent work on processes, threads or a Dask scheduler, seeded
so that results do not depend on the executor.
"""
