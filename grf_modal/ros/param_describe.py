"""Print a running node's parameter descriptors (what `ros2 param describe` shows):

    python -m grf_modal.ros.param_describe /segmenter touchdown liftoff

One block per parameter: description, constraints, and the range where it has one. Exit code 2
when the node's parameter service did not answer within 10 s.
"""
import sys

import rclpy
from rcl_interfaces.srv import DescribeParameters


def main(argv=None) -> int:
    node_name, *names = argv or sys.argv[1:]
    rclpy.init()
    node = rclpy.create_node('grf_modal_param_describe')
    try:
        client = node.create_client(DescribeParameters, f'{node_name}/describe_parameters')
        if not client.wait_for_service(timeout_sec=10.0):
            print(f'{node_name}: no parameter service', file=sys.stderr)
            return 2
        future = client.call_async(DescribeParameters.Request(names=names))
        rclpy.spin_until_future_complete(node, future, timeout_sec=10.0)
        if future.result() is None:
            print(f'{node_name}: no answer', file=sys.stderr)
            return 2
        for d in future.result().descriptors:
            print(f'Parameter name: {d.name}')
            print(f'  Description: {d.description}')
            print(f'  Constraints: {d.additional_constraints}')
            for r in d.floating_point_range:
                print(f'  Min value: {r.from_value}\n  Max value: {r.to_value}')
            for r in d.integer_range:
                print(f'  Min value: {r.from_value}\n  Max value: {r.to_value}')
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
