"""Where and how long the modal fit searches (numba-free).

For grf_modal.fit.search_kernels and its callers: the physical bounds of the nonlinear parameters
(1/s for a decay rate a, rad/s for an angular frequency w), the fixed axes of the screens that
choose the starts, and the solver's budgets and tolerances.
"""
from __future__ import annotations

import numpy as np

TWO_PI = 2.0 * np.pi
# Where each parameter of Eq. (126) sits in the kernels' 12-vector (PARAM_NAMES' order) and in
# theta, their five nonlinear parameters (THETA_NAMES: a1 w1 a2 w2 a3); numba compiles them in
# as constants.
G1, A1, W1, P1, E1, G2, A2, W2, P2, E2, G3, A3 = range(12)
TH_A1, TH_W1, TH_A2, TH_W2, TH_A3 = range(5)
A_MIN = -400.0          # fastest decay of an underdamped mode
# The overdamped mode must decay within a stance (time constant <= 0.1 s): slower, it is a linear
# trend that cancels E with huge G3 (a3 <= -1 gave |G3| up to 10 kN and E1 up to 9.3 kN on the
# bundled data) for no gain (the median NRMSE is equal to 4 digits).
A3_MIN, A3_MAX = -2000.0, -10.0
W1_MIN, W1_MAX = TWO_PI * 0.3, TWO_PI * 12.0
W2_MIN, W2_MAX = TWO_PI * 3.0, TWO_PI * 120.0
JOINT_LO = np.array([A_MIN, W1_MIN, A_MIN, W2_MIN, A3_MIN])     # a1 w1 a2 w2 a3
JOINT_HI = np.array([0.0, W1_MAX, 0.0, W2_MAX, A3_MAX])

# Screen axes; the frequency axes of mode 1 and the fine one of mode 2 scale with the stance's
# duration T and are made per stance (grf_modal.fit.search_kernels).
STAGE1_A = np.array([0.0, -2.0, -8.0, -25.0])                    # mode 1 on the active region
STAGE2_A = np.array([-5.0, -25.0, -70.0, -150.0])                # modes 2 and 3 on its residual
STAGE2_W = TWO_PI * np.geomspace(4.0, 60.0, 10)
STAGE3_A = np.array([-8.0, -40.0, -150.0])
LOCAL2_A = np.array([-1.0, -6.0, -20.0, -60.0])                  # joint: mode 2 finely
LOCAL2_F_MAX = 70.0                                              # Hz
LOCAL3_A = np.array([-30.0, -150.0])                             # and the stagewise a3
COARSE1_A = np.array([0.0, -5.0, -20.0])                         # joint: all five coarsely
COARSE2_A = np.array([-10.0, -40.0, -120.0])
COARSE2_W = TWO_PI * np.geomspace(5.0, 50.0, 7)
COARSE3_A = np.array([-10.0, -60.0])

PROBE_NFEV = 15       # evaluations each joint start gets before the best is refined
TOL = 1e-7            # ftol, xtol and gtol of every least-squares run (MINPACK's meaning)
AMBIGUOUS_PTS = 0.05  # NRMSE points within which another decomposition makes a fit ambiguous
MARGIN = 0.005        # a start is moved this share of the box inside it (LM cannot leave a bound)
POLISH_MARGIN = 1e-6  # ... and the final run's start only this much
