"""cablesim: MuJoCo simulation and model predictive control of tendon-actuated and
constraint-switched robots; the robots and controllers are plugins (README)."""

__version__ = "0.1.0"
