"""The driver: the lane-change and circle courses, the open-loop steering and torques."""
