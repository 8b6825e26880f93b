"""Many runs at once: batches of cars, sweeps and design spaces for optimisation."""
