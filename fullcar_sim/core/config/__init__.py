"""The run's parameters: the schema table, its validation, and the corners' names."""
