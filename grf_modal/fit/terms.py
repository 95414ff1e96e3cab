"""Term kinds of a basis screen (grf_modal.fit.varpro.screen), numba-free for its callers."""

OSC, EXP, CONST = 0, 1, 2
