"""Analysis of runs: ride and handling metrics, the topic contract, frequency responses."""
