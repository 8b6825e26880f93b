"""fullcar_sim: full-vehicle suspension simulation with in-wheel motors, on ROS 2.

Grouped by role: :mod:`fullcar_sim.core` (the model, its kernel, integration,
batches, roads and metrics) needs only numpy and scipy; :mod:`fullcar_sim.nodes`
adds rclpy; :mod:`fullcar_sim.io` holds files and bags; :mod:`fullcar_sim.app` is
``fullcar-sim``, the study, the runner and the test helper.  See the README and doc/.
"""

__version__ = '0.1.0'
