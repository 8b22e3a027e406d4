"""The workspace: scene files, the reachable workspace, scenario generators and the simulator."""
