"""The underactuated 3-link brachiation robot of paper 001."""

from cablesim.robots.brachiation.adapter import BrachiationObservation, BrachiationRobot
from cablesim.robots.brachiation.settings import BrachiationPlant, BrachiationTask

__all__ = ["BrachiationObservation", "BrachiationPlant", "BrachiationRobot", "BrachiationTask"]
