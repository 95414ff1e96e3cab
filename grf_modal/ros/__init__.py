"""ROS-side tooling beside the nodes: process graphs, graph waits, parameter tools.

Isolated process graphs for the demo, tests and benches (procs), graph waits and a parameter setter
(what `ros2 param set` does). The science core (everything in grf_modal/ outside nodes/ and ros/)
imports no rclpy.
"""
