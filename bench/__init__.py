"""The benchmarks of fullcar_sim: ``python -m bench.run`` (``make bench``).

Modules by job: :mod:`bench.measure` times the core in process,
:mod:`bench.pipeline` runs the ROS pipeline and watches its CPU,
:mod:`bench.startup` times a run's start-up from outside,
:mod:`bench.outside` and :mod:`bench.series` judge real-time runs,
:mod:`bench.report` renders the tables, and :mod:`bench.run` runs them all.
:mod:`bench.arrivals` and :mod:`bench.floor` are the processes that run
beside a real-time pipeline.  Run them from the repository's root
(``python -m bench.<module>``), which puts its ``fullcar_sim`` on the path.
"""

import os

# One BLAS thread in every row, as in the Dask workers: otherwise "in process,
# 1 thread" would get a second core from OpenBLAS, busy or spinning.  Set here,
# before any of the package's modules imports numpy.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
