"""The pure core: parameters, the model and its kernel, integration, batches, roads,
metrics, modes and the scene. No ROS: numpy, scipy and (optionally) numba only."""
