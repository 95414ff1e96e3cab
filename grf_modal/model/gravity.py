"""The gravitational acceleration of every model and every weight (m/s^2).

As in the thesis, in a module of its own so that the fitting path does not import the LPM
catalogue.
"""

GRAVITY = 9.81
