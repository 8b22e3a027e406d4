"""The RoboNav-Arm paper's reported results (shared/reference/paper_results.md), as data.

Gazebo Classic + MoveIt, Kinova Gen3 + Robotiq 2F-85, 30 trials per scenario, fixed start;
main table with Llama-3.1-70B-Instruct. Values are mean, std over trials.
"""

from __future__ import annotations

#: scenario -> metric -> (mean, std)
PERFORMANCE = {
    "S1": {"planning_time_s": (18.9, 9.6), "execution_time_s": (45.8, 11.6), "trajectory_points": (42.4, 11.5), "replans": (1.1, 0.3)},
    "S2": {"planning_time_s": (24.7, 10.4), "execution_time_s": (46.1, 13.8), "trajectory_points": (48.3, 14.3), "replans": (1.2, 0.4)},
    "S3": {"planning_time_s": (37.5, 26.0), "execution_time_s": (78.3, 18.7), "trajectory_points": (58.7, 17.8), "replans": (2.0, 1.1)},
    "S4": {"planning_time_s": (59.6, 30.4), "execution_time_s": (93.1, 31.0), "trajectory_points": (68.5, 15.7), "replans": (2.9, 1.3)},
}

#: scenario -> (trials, successful)
SUCCESS = {"S1": (30, 30), "S2": (30, 30), "S3": (30, 28), "S4": (30, 25)}

#: model -> scenario -> metric -> (mean, std)   (S3 / S4 only)
LLM_COMPARISON = {
    "DeepSeek-V4-Flash": {
        "S3": {"planning_time_s": (61.0, 31.1), "execution_time_s": (108.0, 45.8), "trajectory_points": (53.9, 15.2), "replans": (2.5, 1.1)},
        "S4": {"planning_time_s": (89.0, 39.1), "execution_time_s": (170.69, 77.46), "trajectory_points": (59.8, 16.13), "replans": (3.6, 1.26)},
    },
    "Qwen-480B-A35B-Instruct": {
        "S3": {"planning_time_s": (62.9, 29.7), "execution_time_s": (110.1, 40.5), "trajectory_points": (55.4, 10.0), "replans": (2.6, 1.0)},
        "S4": {"planning_time_s": (105.0, 18.4), "execution_time_s": (182.35, 57.65), "trajectory_points": (68.2, 18.96), "replans": (3.9, 0.74)},
    },
    "Llama-3.1-70B-Instruct": {
        "S3": {"planning_time_s": (37.5, 26.0), "execution_time_s": (73.3, 18.7), "trajectory_points": (58.7, 17.8), "replans": (2.0, 1.1)},
        "S4": {"planning_time_s": (59.6, 30.4), "execution_time_s": (93.1, 31.0), "trajectory_points": (68.5, 15.7), "replans": (2.9, 1.3)},
    },
}
