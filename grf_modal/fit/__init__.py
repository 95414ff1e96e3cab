"""The fit engine: the per-stance fit of Eq. (126), its compiled search, priors and errors."""
