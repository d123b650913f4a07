"""dualweld_sim: offline programming and simulation of coordinated robotic arc welding."""
__version__ = "0.1.0"
