"""Simulation: the compiled kernel, the integrator, external commands and controllers."""
