"""Runner profiles: each foot's consensus of one trial, saved as JSON.

A later trial (offline, or the live decomposer from its first stance) then starts from the runner's
modes instead of learning them again.

The file: {"format": "grf_modal.profile", "version": 1, "source": ..., "budget_pct": b,
"feet": {"1": {"a1": ..., "w1": ..., "a2": ..., "w2": ..., "a3": ...}, "2": {...}}}, the
nonlinear parameters in 1/s and rad/s (grf_modal.fit.fitting.THETA_NAMES).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from grf_modal.errors import ConfigError
from grf_modal.fit.fitting import Prior
from grf_modal.fit.fitting import THETA_NAMES
from grf_modal.fit.status import PRIOR_BUDGET_PCT

FORMAT, VERSION = 'grf_modal.profile', 1


def save_profile(path, priors: dict[int, Prior], source: str = '') -> None:
    """Write priors (foot -> Prior) to path as a runner profile."""
    feet = {str(foot): dict(zip(THETA_NAMES, map(float, p.mu)))
            for foot, p in sorted(priors.items()) if foot}
    budgets = {p.budget_pct for p in priors.values()}
    doc = {'format': FORMAT, 'version': VERSION, 'source': str(source),
           'budget_pct': budgets.pop() if len(budgets) == 1 else None, 'feet': feet}
    Path(path).write_text(json.dumps(doc, indent=1) + '\n')


def load_profile(path, budget_pct: float | None = None) -> dict[int, Prior]:
    """Load the per-foot priors of the runner profile at path.

    foot -> Prior of the runner profile at path (budget_pct: the prior's budget, default the
    profile's own). ConfigError naming the file and what is wrong with it.
    """
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError(f'profile {path}: not a readable JSON file ({exc})') from None
    if not isinstance(doc, dict) or doc.get('format') != FORMAT:
        raise ConfigError(f'profile {path}: not a grf_modal runner profile (no "format": '
                          f'"{FORMAT}")')
    if doc.get('version') != VERSION:
        raise ConfigError(f'profile {path}: version {doc.get("version")!r}, this grf_modal '
                          f'reads {VERSION}')
    budget = budget_pct if budget_pct is not None else doc.get('budget_pct') or PRIOR_BUDGET_PCT
    priors = {}
    for foot, theta in (doc.get('feet') or {}).items():
        try:
            mu = np.array([float(theta[n]) for n in THETA_NAMES])
            key = int(foot)
        except (KeyError, TypeError, ValueError):
            raise ConfigError(f'profile {path}: foot {foot!r} needs numbers for '
                              f'{", ".join(THETA_NAMES)}') from None
        if key not in (1, 2) or not all(map(math.isfinite, mu)) or not (mu[[1, 3]] > 0).all():
            raise ConfigError(f'profile {path}: foot {foot!r} is not foot 1 or 2 with finite '
                              'values and positive frequencies w1, w2')
        priors[key] = Prior(mu, budget)
    if not priors:
        raise ConfigError(f'profile {path}: no foot')
    return priors
