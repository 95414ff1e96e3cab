"""What a full garbage collection costs a node once its fit kernels are loaded, with the
ahead-of-time build and with numba's JIT, before and after gc.freeze() (what every node does
once built, grf_modal.nodes.node.run): each measured in a fresh process, the fastest of 5.

    python bench/gc_pause.py
"""
import subprocess
import sys

PROBE = '''
import gc, sys, time
import rclpy                                  # a node's heap holds rclpy too
from grf_modal.fit import search
if sys.argv[1] == 'jit':
    from grf_modal.fit import search_kernels
    search._kernels, search.SOURCE = search_kernels, 'jit'
from grf_modal.fit.fitting import warm_up
warm_up()
def full_ms():
    runs = []
    for _ in range(5):
        t0 = time.perf_counter(); gc.collect(); runs.append(1e3 * (time.perf_counter() - t0))
    return min(runs)
tracked, before = len(gc.get_objects()), full_ms()
gc.freeze()
print(search.SOURCE, tracked, before, full_ms())
'''


def main():
    print(f'{"kernels":8} {"objects":>8} {"full collection ms":>19} {"after gc.freeze ms":>19}')
    for kind in ('aot', 'jit'):
        out = subprocess.run([sys.executable, '-c', PROBE, kind], capture_output=True,
                             text=True, check=True).stdout.split()
        print(f'{out[0]:8} {int(out[1]):>8} {float(out[2]):>19.1f} {float(out[3]):>19.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
