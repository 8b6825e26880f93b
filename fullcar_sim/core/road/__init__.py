"""Roads: analytic and ISO 8608 profiles, CSV and OpenCRG files, the per-corner input."""
