"""The Kinova Gen3 7-DOF + Robotiq 2F-85 model, its limits and its kinematics."""

from robonav.robot.model import MODEL_PATH, RobotModel, load_robot

__all__ = ["MODEL_PATH", "RobotModel", "load_robot"]
