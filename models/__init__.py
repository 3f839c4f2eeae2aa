"""The MJCF files of the shipped robots, installed as the package ``cablesim.models`` (the one
source of every physical parameter)."""
