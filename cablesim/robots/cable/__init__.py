"""The spatial 6-cable robot of paper 000."""

from cablesim.robots.cable.adapter import CableObservation, CableRobot
from cablesim.robots.cable.settings import CablePlant, CableTask

__all__ = ["CableObservation", "CablePlant", "CableRobot", "CableTask"]
