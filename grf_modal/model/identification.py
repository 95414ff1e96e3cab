"""The bodies behind the modes: a two-mass LPM identified from one stance's fit.

A linear two-mass LPM from one stance's modal fit: the inverse of the thesis' chapter 4, which goes
from an LPM to its modes.

The model (x positive downwards, from touchdown): an upper mass m1 on a leg spring k1 over a
lower mass m2, which meets the ground through a contact with a spring k2 and a damper c2.

* ``kelvin_voigt`` (two underdamped modes; Verheul et al. 2019): k2 and c2 side by side.
  Four states, four poles, the GRF k2 x2 + c2 v2.
* ``zener`` (two underdamped modes and the overdamped one): c2 in series with a spring k3
  (a massless node z between them), k2 beside that branch: the standard linear solid of the
  thesis' adapted Zener contact with its 0.01 kg mass taken to zero. The node adds the fifth,
  real, pole: the overdamped mode. GRF k2 x2 + k3 z.

What the modes determine. Poles do not change when every mass, stiffness and damper is scaled
alike, so they give the parameters per unit lower mass: w1^2 = k1/m1, and k1/m2, k2/m2, c2/m2,
k3/m2 -- exactly as many as there are pole coordinates (4 for Kelvin-Voigt, 5 for Zener), in
closed form from the characteristic polynomial, with no search. Hence the mass ratio m1/m2,
the leg and ground stiffness per kg and the damping ratio are determined; absolute masses are
not. The static force (the fit's E1 + E2) is the body weight (m1 + m2) g, which sets the scale.
The modal amplitudes (G, phase, per mode) then fix the touchdown state (positions, velocities,
node) by one linear solve. A stance whose modes no positive masses, stiffnesses and damping can
reproduce is not identifiable, and the reason says which parameter would not be physical.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from grf_modal.model.gravity import GRAVITY
from grf_modal.model.modal_model import ModalParams

UNDAMPED = 1e-6         # damping ratio below which a fitted mode counts as undamped
KINDS = ('kelvin_voigt', 'zener')
VALUE_NAMES = ('mass_ratio', 'k_leg_per_kg', 'k_ground_per_kg', 'zeta_ground',
               'k_series_per_kg', 'body_mass_kg')


class NotIdentifiable(ValueError):
    """No positive two-mass model has these modes; the message says why."""


@dataclass(frozen=True)
class TwoMassLPM:
    """A two-mass LPM with a Kelvin-Voigt or Zener ground contact (see the module docstring).

    kg, N/m, N s/m; k3 = inf for Kelvin-Voigt. y0: touchdown state (x1, v1, x2, v2[, z]) in m,
    m/s (downwards).
    """

    kind: str
    m1: float
    m2: float
    k1: float
    k2: float
    c2: float
    k3: float
    y0: tuple[float, ...] = field(default=())
    g: float = GRAVITY

    @property
    def body_mass_kg(self) -> float:
        return self.m1 + self.m2

    def values(self) -> dict[str, float]:
        """Return the determined combinations of the body's parameters.

        The determined combinations: m1/m2, k1, k2 (and k3) per kg of body mass, and the
        contact's damping ratio c2 / (2 sqrt(k2 m2)) (k3 NaN for Kelvin-Voigt).
        """
        bm = self.body_mass_kg
        return {'mass_ratio': self.m1 / self.m2, 'k_leg_per_kg': self.k1 / bm,
                'k_ground_per_kg': self.k2 / bm,
                'zeta_ground': self.c2 / (2.0 * np.sqrt(self.k2 * self.m2)) if self.k2 > 0
                else float('nan'),
                'k_series_per_kg': self.k3 / bm if np.isfinite(self.k3) else float('nan'),
                'body_mass_kg': bm}

    def system(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(F, f, h) of y' = F y + f, GRF = h . y."""
        m1, m2, k1, k2, c2, k3 = self.m1, self.m2, self.k1, self.k2, self.c2, self.k3
        if self.kind == 'kelvin_voigt':
            F = np.array([[0, 1, 0, 0], [-k1 / m1, 0, k1 / m1, 0], [0, 0, 0, 1],
                          [k1 / m2, 0, -(k1 + k2) / m2, -c2 / m2]], dtype=float)
            return F, np.array([0, self.g, 0, self.g]), np.array([0, 0, k2, c2])
        F = np.array([[0, 1, 0, 0, 0], [-k1 / m1, 0, k1 / m1, 0, 0], [0, 0, 0, 1, 0],
                      [k1 / m2, 0, -(k1 + k2) / m2, 0, -k3 / m2],
                      [0, 0, 0, 1, -k3 / c2]], dtype=float)
        return F, np.array([0, self.g, 0, self.g, 0]), np.array([0, 0, k2, 0, k3])

    def poles(self) -> NDArray[np.complex128]:
        return np.linalg.eigvals(self.system()[0])

    def modal_params(self) -> ModalParams:
        """Return its modes as the modal model's parameters.

        Its modes as the modal model's parameters (thesis ch. 4): the two underdamped pairs
        by frequency, the overdamped mode (Zener), the static force in E1 (E2 = 0).
        """
        F, f, h = self.system()
        lam, phi = np.linalg.eig(F)
        y_p = -np.linalg.solve(F, f)
        beta = (h @ phi) * np.linalg.solve(phi, np.asarray(self.y0, dtype=complex) - y_p)
        pairs = sorted((i for i in range(lam.size) if lam[i].imag > 0), key=lambda i: abs(lam[i]))
        _require(len(pairs) == 2, f'{len(pairs)} underdamped modes, not 2')
        g = [(2 * abs(beta[i]), np.angle(2j * beta[i])) for i in pairs]
        real = [i for i in range(lam.size) if abs(lam[i].imag) <= 1e-9 * abs(lam[i])]
        g3, a3 = (float(beta[real[0]].real), float(lam[real[0]].real)) if real else (0.0, 0.0)
        (G1, p1), (G2, p2) = g
        return ModalParams(G1, lam[pairs[0]].real, lam[pairs[0]].imag, p1, float(h @ y_p),
                           G2, lam[pairs[1]].real, lam[pairs[1]].imag, p2, 0.0, g3, a3)

    def grf(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """GRF (N) at t (s from touchdown) from y0, contact throughout (modal superposition)."""
        F, f, h = self.system()
        lam, phi = np.linalg.eig(F)
        y_p = -np.linalg.solve(F, f)                         # the static (weight) state
        c = np.linalg.solve(phi, np.asarray(self.y0, dtype=complex) - y_p)
        t = np.asarray(t, dtype=float)
        return float(h @ y_p) + np.real((h @ phi * c) @ np.exp(np.outer(lam, t)))


def _modal_terms(p: ModalParams, three: bool):
    """Return the modes' poles and output amplitudes, and the static force (N).

    (poles, output amplitudes beta) with the modes as sum beta_i e^{pole_i t}, the static force
    E1 + E2 (N).
    """
    poles, beta = [], []
    for G, a, w, phase in ((p.G1, p.a1, p.w1, p.p1), (p.G2, p.a2, p.w2, p.p2)):
        b = G * np.exp(1j * phase) / 2j                      # G e^{at} sin(wt + phase)
        poles += [complex(a, w), complex(a, -w)]
        beta += [b, np.conj(b)]
    if three:
        poles.append(complex(p.a3, 0.0))
        beta.append(complex(p.G3, 0.0))
    return np.array(poles), np.array(beta), p.E1 + p.E2


def _require(ok: bool, reason: str) -> None:
    if not ok:
        raise NotIdentifiable(reason)


def identify(params: ModalParams, modes_used: int = 0) -> TwoMassLPM:
    """Identify the two-mass LPM whose modes and GRF are those of a fit.

    Parameters
    ----------
    params : ModalParams
        The 12 parameters of Eq. (126).
    modes_used : int
        2: a Kelvin-Voigt body; 3: a Zener body; 0: three unless G3 is 0.

    Returns
    -------
    TwoMassLPM
        Masses, stiffnesses and damping (per kg of body mass, from E1 + E2 = m g).

    Raises
    ------
    NotIdentifiable
        With the reason, where no positive masses, stiffnesses and damping reproduce them.
    """
    model, poles, beta = _lumped(params, modes_used)
    return _with_touchdown_state(model, poles, beta)


def _lumped(params: ModalParams, modes_used: int):
    """Give (the LPM without its touchdown state, the fit's poles, their output amplitudes)."""
    three = modes_used == 3 or (modes_used == 0 and params.G3 != 0.0)
    poles, beta, static = _modal_terms(params, three)
    _require(np.all(np.isfinite(poles)) and np.isfinite(static), 'the fit is not finite')
    _require(min(params.w1, params.w2) > 0, 'a damped frequency is zero')
    for k, z in ((1, complex(params.a1, params.w1)), (2, complex(params.a2, params.w2))):
        # an undamped mode (the fit at its bound a = 0) is one in which the contact's damper
        # does not move: the limit m1/m2 -> 0, not a body
        _require(-z.real > UNDAMPED * abs(z), f'mode {k} is undamped (a{k} at its bound 0): '
                 'no two-mass body with a damped contact has an undamped mode')
    _require(not three or params.a3 < 0, 'the overdamped mode does not decay (a3 >= 0)')
    _require(static > 0, f'the static force E1 + E2 = {static:.1f} N is not a weight')
    p = np.real(np.poly(poles))                  # monic characteristic polynomial, s^n first
    bm = static / GRAVITY
    if not three:                                # s^4 + d s^3 + (A + L + q) s^2 + A d s + A q
        d = p[1]
        A = p[3] / d
        _require(A > 0, 'the leg frequency k1/m1 would be negative')
        q = p[4] / A
        L = p[2] - A - q
        per_m2 = {'k1': L, 'k2': q, 'c2': d, 'k3': np.inf}
    else:                      # s^5 + b s^4 + (L + q + r + A) s^3 + b (L + q + A) s^2
        b = p[1]               # + A (q + r) s + A b q
        s2 = p[3] / b
        r = p[2] - s2
        _require(r > 0, 'the overdamped mode needs a negative series stiffness')
        A = (p[4] - p[5] / b) / r
        _require(A > 0, 'the leg frequency k1/m1 would be negative')
        q = p[5] / (A * b)
        L = s2 - q - A
        per_m2 = {'k1': L, 'k2': q, 'c2': r / b, 'k3': r}
    _require(per_m2['k1'] > 0, f'the mass ratio m1/m2 would be {per_m2["k1"] / A:.3g} '
                               '(not positive)')
    _require(per_m2['k2'] >= 0, f'the ground stiffness would be negative '
                                f'({per_m2["k2"]:.3g} N/m per kg of the lower mass)')
    _require(per_m2['c2'] > 0, 'the contact damping would not be positive')
    ratio = per_m2['k1'] / A                     # m1/m2 = (k1/m2) / (k1/m1)
    m2 = bm / (1.0 + ratio)
    model = TwoMassLPM('zener' if three else 'kelvin_voigt', m1=ratio * m2, m2=m2,
                       **{k: v * m2 for k, v in per_m2.items()})
    return model, poles, beta


def _with_touchdown_state(model: TwoMassLPM, poles, beta) -> TwoMassLPM:
    """Set the model's y0 so that each mode's output amplitude is beta (pole by pole)."""
    F, f, h = model.system()
    lam, phi = np.linalg.eig(F)
    match = [int(np.argmin(np.abs(lam - z))) for z in poles]
    _require(len(set(match)) == len(poles), 'two fitted modes map to one pole of the model')
    out = h @ phi[:, match]
    _require(np.all(np.abs(out) > 1e-12 * np.max(np.abs(out))),
             'a mode is not seen in the ground force of the model')
    y_p = -np.linalg.solve(F, f)
    y0 = y_p + phi[:, match] @ (beta / out)
    _require(np.max(np.abs(y0.imag)) <= 1e-6 * max(1e-9, np.max(np.abs(y0.real))),
             'the touchdown state would not be real')
    return replace(model, y0=tuple(float(v) for v in y0.real))


SE_NAMES = tuple(f'id_se_{n}' for n in VALUE_NAMES)
ROW_NAMES = ('id_model', *(f'id_{n}' for n in VALUE_NAMES), *SE_NAMES, 'id_reason')
# The parameters the identified values depend on (the poles and the static force E = E1 + E2),
# their names in the fit's covariance (grf_modal.fit.uncertainty.identifiable)
_DEPENDS_ON = ('a1', 'w1', 'a2', 'w2', 'a3', 'E1')
STEP_REL = 1e-6          # forward-difference step of the delta method, relative


def standard_errors(params: ModalParams, modes_used: int, model: TwoMassLPM, cov,
                    names) -> dict[str, float]:
    """Return the standard errors id_se_<value> of the identified values (delta method).

    id_se_<value> of the values of model, identified from params, propagated from the fit's
    covariance cov of the parameters names (delta method: forward differences of identify in
    the poles and the static force; the values do not depend on the touchdown state, which is
    not solved for); NaN without a covariance, or where a perturbed fit is not identifiable.
    """
    out = dict.fromkeys(SE_NAMES, float('nan'))
    if cov is None:
        return out
    index = {n: i for i, n in enumerate(names)}
    used = [n for n in _DEPENDS_ON if n in index]
    base = np.array(list(model.values().values()))
    jac = np.empty((base.size, len(used)))
    for j, name in enumerate(used):
        value = getattr(params, name)
        step = STEP_REL * max(abs(value), 1.0)
        try:
            moved = _lumped(replace(params, **{name: value + step}), modes_used)[0]
        except NotIdentifiable:
            return out
        jac[:, j] = (np.array(list(moved.values().values())) - base) / step
    sub = cov[np.ix_([index[n] for n in used], [index[n] for n in used])]
    var = np.einsum('ij,jk,ik->i', jac, sub, jac)
    for name, v, b in zip(SE_NAMES, var, base):
        out[name] = float(np.sqrt(v)) if np.isfinite(b) else float('nan')
    return out


def identified_row(params: ModalParams | None, modes_used: int, cov=None,
                   names: tuple[str, ...] = ()) -> dict:
    """Per-stance row values of the identified body.

    Per-stance row values: id_model (kelvin_voigt, zener, or '' when not identifiable),
    id_<value> for VALUE_NAMES (NaN when not identifiable), their standard errors id_se_<value>
    from the fit's covariance cov of the parameters names (NaN without one) and id_reason (why
    not, else '').
    """
    out = dict.fromkeys(ROW_NAMES[1:-1], float('nan'))
    if params is None:
        return {'id_model': '', **out, 'id_reason': 'no fit'}
    try:
        model = identify(params, modes_used)
    except NotIdentifiable as exc:
        return {'id_model': '', **out, 'id_reason': str(exc)}
    out.update({f'id_{k}': float(v) for k, v in model.values().items()})
    out.update(standard_errors(params, modes_used, model, cov, names))
    return {'id_model': model.kind, **out, 'id_reason': ''}
