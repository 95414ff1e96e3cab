"""Why a stance fit ended as it did: the statuses of a FitResult, in their wire order (the
status code on stance/modes is the index in STATUSES). Kept apart from the solver so that the
codec, and the nodes that only encode, need not load it."""

STATUS_OK = 'ok'
STATUS_NOT_CONVERGED = 'not_converged'
STATUS_TOO_SHORT = 'too_short'
STATUS_NOT_FINITE = 'not_finite'
STATUS_NO_LOAD = 'no_load'
STATUS_ERROR = 'error'
STATUSES = (STATUS_OK, STATUS_NOT_CONVERGED, STATUS_TOO_SHORT, STATUS_NOT_FINITE,
            STATUS_NO_LOAD, STATUS_ERROR)
