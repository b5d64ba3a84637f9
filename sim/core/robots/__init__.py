"""Robot models by name: `load_robot("panda")` returns the robot as an MjSpec plus what a
controller needs to know about it (joints, limits, home pose, the action's last channel)."""

from sim.core.robots.base import ActionChannel, JointRobot, RobotModel
from sim.core.robots.registry import ROBOTS, load_robot

__all__ = ["ROBOTS", "ActionChannel", "JointRobot", "RobotModel", "load_robot"]
