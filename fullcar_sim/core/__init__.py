"""The pure core: no ROS, only numpy, scipy and (optionally) numba.

Subpackages by role, each importing only those before it in this list
(``test/test_layers.py`` holds the order):

- :mod:`.config`: the parameter schema, its validation and the corners' names;
- :mod:`.runtime`: a real-time loop's timing and stall sampling;
- :mod:`.road`: road profiles, OpenCRG, the per-corner road input;
- :mod:`.driver`: the courses and the open-loop driver inputs;
- :mod:`.vehicle`: the car's lumped model, its state space, modes and LQR design;
- :mod:`.sim`: the numba kernel, the integrator, commands and controllers;
- :mod:`.analysis`: ride and handling metrics, the topic contract, frequency responses;
- :mod:`.explore`: batches of cars and design spaces for sweeps and optimisation.
"""
