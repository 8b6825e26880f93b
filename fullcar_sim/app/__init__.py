"""What users run: ``fullcar-sim`` and its study, the process runner, the launch
plan shared with the launch file, and the launch-free test helper."""
