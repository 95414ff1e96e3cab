"""The modal model (Eq. 126), the modal analysis of LPMs and the two-mass body behind it."""
