"""Why a stance fit ended as it did: the statuses and the prior's reasons, in wire order.

The statuses of a FitResult and what its prior did, in their wire order (the status and
prior_reason codes on stance/modes are the indices in STATUSES and PRIOR_REASONS), and the prior's
default budget. Kept apart from the solver so that the codec, the CLI, the Python API and the nodes
that only encode need not load it.
"""

STATUS_OK = 'ok'
STATUS_NOT_CONVERGED = 'not_converged'
STATUS_TOO_SHORT = 'too_short'
STATUS_NOT_FINITE = 'not_finite'
STATUS_NO_LOAD = 'no_load'
STATUS_ERROR = 'error'
STATUSES = (STATUS_OK, STATUS_NOT_CONVERGED, STATUS_TOO_SHORT, STATUS_NOT_FINITE,
            STATUS_NO_LOAD, STATUS_ERROR)

PRIOR_BUDGET_PCT = 0.10   # the most NRMSE (points) a prior may cost a stance, by default
# What a fit with a prior did: none asked; the prior's fit kept, in the consensus' family; the
# prior's fit kept, in another family (the consensus' family costs the stance more than the
# budget); the free fit kept (the prior's fit, through the choice of modes, cost more than the
# budget).
PRIOR_REASONS = ('none', 'consensus', 'other_family', 'over_budget')
