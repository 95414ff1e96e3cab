"""Lumped parameter models of the thesis: a catalogue by name.

``MODELS[name]()`` builds a model with the thesis' parameters; every model has
``stance(rate_hz) -> (t s, GRF N)``; linear ones (``LinearLPM``) also ``analysis()`` and
``modes()`` (thesis ch. 4). ``FITTABLE[name]`` = (builder, free parameter names) for fitting.
"""
from __future__ import annotations

from functools import partial

from grf_modal.lpm import catalogue
from grf_modal.lpm.alexander import PaddedFoot
from grf_modal.lpm.blickhan import SpringMass1D
from grf_modal.lpm.blickhan import SpringMass2D
from grf_modal.lpm.clark import ClarkTwoMass
from grf_modal.lpm.network import LinearLPM
from grf_modal.lpm.nigg_liu import NiggLiu

MODELS = {
    'spring_mass': SpringMass1D,
    'spring_mass_2d': SpringMass2D,
    'alexander': PaddedFoot,
    'nigg_liu_soft': partial(NiggLiu, 'soft'),
    'nigg_liu_hard': partial(NiggLiu, 'hard'),
    'clark': ClarkTwoMass.table3,
    'verheul': lambda: catalogue.verheul_table5('optimized')[0],
    'azm5_soft': partial(catalogue.azm5_table8, 'soft'),
    'azm5_hard': partial(catalogue.azm5_table8, 'hard'),
    'lpm3_soft': partial(catalogue.lpm3_table11, 'soft'),
    'lpm3_hard': partial(catalogue.lpm3_table11, 'hard'),
    'lpm3_table12': catalogue.lpm3_table12,
    'lpm3_table21': catalogue.lpm3_table21,
}
IMPLAUSIBLE = catalogue.IMPLAUSIBLE


def get_model(name: str):
    """Build a catalogue model; ValueError naming the known ones for an unknown name."""
    if name not in MODELS:
        raise ValueError(f"unknown model {name!r}; known: {', '.join(sorted(MODELS))}")
    return MODELS[name]()


def linear_network(model) -> LinearLPM | None:
    """Return the LinearLPM behind a model (for modal analysis), None for a nonlinear one."""
    if isinstance(model, LinearLPM):
        return model
    if isinstance(model, SpringMass1D):
        return model.as_network()
    return None


def _spring_mass(k, v0, *, m):
    return SpringMass1D(m=m, k=k, v0=v0).as_network()


def fittable(name: str, body_mass_kg: float):
    """Return the builder and start values to fit a model's free parameters.

    (builder, start values) to fit a model's free parameters to a stance of a runner of
    body_mass_kg; the masses scale with body mass where the model has them.
    """
    scale = body_mass_kg / catalogue.MT
    if name.startswith('lpm3'):
        base = get_model(name if name in MODELS else 'lpm3_soft')
        m0, m1, _ = base.masses
        (_, _, k0), (_, _, k01), (_, _, k1) = base.springs
        (_, _, c0), (_, _, c1) = base.dampers
        return (partial(catalogue.lpm3, m_total=body_mass_kg),
                {'k0': k0 * scale, 'k01': k01 * scale, 'k1': k1 * scale, 'c0': c0 * scale,
                 'c1': c1 * scale, 'm1': m1 * scale})
    if name.startswith('azm5'):
        base = get_model(name if name in MODELS else 'azm5_soft')
        return (catalogue.azm5, {'k0': base.springs[0][2], 'k01': base.springs[1][2],
                                 'c0': base.dampers[0][2]})
    if name == 'spring_mass':
        return (partial(_spring_mass, m=body_mass_kg), {'k': 20000.0 * scale, 'v0': 1.0})
    raise ValueError(f"model {name!r} cannot be fitted; fittable: spring_mass, azm5_soft, "
                     f"azm5_hard, lpm3_soft, lpm3_hard")
