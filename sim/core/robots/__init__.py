"""Robot models by name: `load_robot("panda")` returns the arm as an MjSpec plus what a
controller needs to know about it (joints, limits, home pose)."""

from sim.core.robots.base import RobotModel
from sim.core.robots.registry import ROBOTS, load_robot

__all__ = ["ROBOTS", "RobotModel", "load_robot"]
