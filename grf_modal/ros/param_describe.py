"""Print a running node's parameter descriptors (what `ros2 param describe` shows).

    python -m grf_modal.ros.param_describe /segmenter touchdown liftoff

One block per parameter: description, constraints, and the range where it has one. Exit code 2
when the node's parameter service did not answer within 10 s.
"""
import sys

from rcl_interfaces.srv import DescribeParameters

from grf_modal.ros.param_set import call


def main(argv=None) -> int:
    node_name, *names = argv or sys.argv[1:]
    response = call(node_name, DescribeParameters, 'describe_parameters',
                    DescribeParameters.Request(names=names))
    if response is None:
        return 2
    for d in response.descriptors:
        print(f'Parameter name: {d.name}')
        print(f'  Description: {d.description}')
        print(f'  Constraints: {d.additional_constraints}')
        for r in (*d.floating_point_range, *d.integer_range):
            print(f'  Min value: {r.from_value}\n  Max value: {r.to_value}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
