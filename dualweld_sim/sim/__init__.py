"""MuJoCo model assembly, actuation and recording."""
