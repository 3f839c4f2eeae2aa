"""cablesim: MuJoCo simulation and model predictive control of a spatial cable robot
and an underactuated brachiation robot."""

__version__ = "0.1.0"
