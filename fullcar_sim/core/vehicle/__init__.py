"""The vehicle: lumped parameters, matrices, state space, modes and the LQR design."""
