"""Set one parameter of a running node (what `ros2 param set` does), printing the outcome.

    python -m grf_modal.ros.param_set /segmenter touchdown 80.0

Exit code 0 when the node accepted the value, 1 when it refused (its reason is printed),
2 when the node's parameter service did not answer within 10 s.
"""
import sys

import rclpy
from rcl_interfaces.msg import Parameter
from rcl_interfaces.msg import ParameterValue
from rcl_interfaces.srv import SetParameters
import yaml


def parameter_value(text: str) -> ParameterValue:
    """Parse a ParameterValue from YAML text (80.0 -> double, 80 -> integer, abc -> string)."""
    v = yaml.safe_load(text)
    pv = ParameterValue()
    if isinstance(v, bool):
        pv.type, pv.bool_value = 1, v
    elif isinstance(v, int):
        pv.type, pv.integer_value = 2, v
    elif isinstance(v, float):
        pv.type, pv.double_value = 3, v
    else:
        pv.type, pv.string_value = 4, str(v)
    return pv


def call(node_name: str, srv_type, service: str, request):
    """Call a running node's parameter service; None after saying why there is no answer.

    The response of a running node's parameter service (the ROS CLI's way), or None after
    saying on stderr why there is none (no service, no answer within 10 s).
    """
    rclpy.init()
    node = rclpy.create_node('grf_modal_param_client')
    try:
        client = node.create_client(srv_type, f'{node_name}/{service}')
        if not client.wait_for_service(timeout_sec=10.0):
            print(f'{node_name}: no parameter service', file=sys.stderr)
            return None
        future = client.call_async(request)
        rclpy.spin_until_future_complete(node, future, timeout_sec=10.0)
        if future.result() is None:
            print(f'{node_name}: no answer', file=sys.stderr)
        return future.result()
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def main(argv=None) -> int:
    node_name, name, text = (argv or sys.argv[1:])[:3]
    response = call(node_name, SetParameters, 'set_parameters', SetParameters.Request(
        parameters=[Parameter(name=name, value=parameter_value(text))]))
    if response is None:
        return 2
    result = response.results[0]
    print('accepted' if result.successful else f'refused: {result.reason}')
    return 0 if result.successful else 1


if __name__ == '__main__':
    sys.exit(main())
