"""The published constants and closed forms that both the rules (:mod:`frictionride.parameters`)
and the models use, kept below both so that the imports run one way: the ORE B176 levels and
the grid the profile is synthesised on (:mod:`frictionride.irregularity`), and the two
published Wb weightings with their analogue factors and settling time
(:mod:`frictionride.comfort`). Those modules re-export every name defined here.

numpy only, and :mod:`frictionride.arithmetic` for the one LAPACK call (the factors' poles).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from types import MappingProxyType

import numpy as np

from . import arithmetic
from .errors import ParameterError

# --- ORE B176: the vertical levels, and the synthesis grid --------------------------------
#: Vertical ORE B176 amplitudes A in m*rad of the named track levels.
LEVEL_AMPLITUDES_M_RAD = {"low": 4.032e-7, "high": 1.080e-6}

#: Synthesis period in m for every run up to this length
#: (see :func:`frictionride.irregularity.synthesize`).
SYNTHESIS_PERIOD_M = 8192.0
# Coarsest synthesis step, and the minimum number of samples per shortest wavelength.
_BASE_STEP_M = 0.1
_SAMPLES_PER_WAVELENGTH = 30.0
# Largest real FFT the synthesis will allocate (~64 MiB of float64 plus the spectrum).
MAX_SYNTHESIS_SAMPLES = 2**23


def synthesis_grid(length_m: float, wavelength_min_m: float) -> tuple[float, float]:
    """(period_m, step_m) of the synthesis; both depend only on their stated inputs."""
    if length_m <= SYNTHESIS_PERIOD_M:
        period_m = SYNTHESIS_PERIOD_M
    else:
        period_m = float(2 ** math.ceil(math.log2(length_m)))
    step_m = _BASE_STEP_M
    # 1e-9 tolerance: 30*0.1 is 3.0000000000000004 in binary, and 3 m must keep the 0.1 m step.
    while wavelength_min_m < _SAMPLES_PER_WAVELENGTH * step_m * (1 - 1e-9):
        step_m /= 2
    return period_m, step_m


# --- Wb: vertical acceleration on the floor ---------------------------------------------
@dataclass(frozen=True)
class WbWeighting:
    """One published parameter set of the Wb weighting, as its source writes it: ``name``
    (the key of :data:`WB_WEIGHTINGS`), the ``standard`` it is the Wb of, the ``source`` of
    the values.

    Frequencies in Hz, Q and K dimensionless. The band limits f1 (high pass) and f2 (low
    pass) are second-order Butterworth (Q = 1/sqrt 2); f3, f4, q4 the acceleration-velocity
    transition; f5, q5, f6, q6 the upward step, whose gain goes from ``step_gain_low`` below
    f5 to ``step_gain_low (f6/f5)^2`` above f6 (0.4 to 1.024 in both sets). ``k`` is the gain
    K as the source prints it: the step's low-frequency gain when ``k_is_high_frequency_gain``
    is false (step ``K (1 + s/(q5 w5) + s^2/w5^2) / (1 + s/(q6 w6) + s^2/w6^2)``), its
    high-frequency gain when true (step ``K (w5^2/w6^2) (1 + ...) / (1 + ...)``, i.e. K times
    the ratio of the monic polynomials ``(s^2 + w5 s/q5 + w5^2) / (s^2 + w6 s/q6 + w6^2)``).
    """

    name: str
    standard: str
    source: str
    f1_hz: float
    f2_hz: float
    f3_hz: float
    f4_hz: float
    q4: float
    f5_hz: float
    q5: float
    f6_hz: float
    q6: float
    k: float
    k_is_high_frequency_gain: bool

    @property
    def step_gain_low(self) -> float:
        """Gain of the upward step below f5 (dimensionless)."""
        if self.k_is_high_frequency_gain:
            return self.k * (self.f5_hz / self.f6_hz) ** 2
        return self.k


#: Wb of EN 12299 as the railway comfort codes implement it (PyRidy
#: ``pyridy/processing/comfort.py``, comfpy ``comfpy/filters.py``); the default.
WB_EN12299 = WbWeighting(
    name="en12299",
    standard="EN 12299",
    source="EN 12299 as coded by PyRidy (pyridy/processing/comfort.py) and comfpy "
    "(comfpy/filters.py)",
    f1_hz=0.4,
    f2_hz=100.0,
    f3_hz=16.0,
    f4_hz=16.0,
    q4=0.63,
    f5_hz=2.5,
    q5=0.8,
    f6_hz=4.0,
    q6=0.8,
    k=0.4,
    k_is_high_frequency_gain=False,
)
#: Wb of ISO 2631-4:2001 and ISO 8041 (parameters of ISO 8041 as tabulated in the Larson Davis
#: HVM200 manual, Table 3.1; ISO 2631-4 Table A.1 differs only in rounding Q1 to 0.71).
WB_ISO2631 = WbWeighting(
    name="iso2631",
    standard="ISO 2631-4 / ISO 8041",
    source="ISO 8041 as tabulated in the Larson Davis HVM200 manual, Table 3.1",
    f1_hz=0.4,
    f2_hz=100.0,
    f3_hz=16.0,
    f4_hz=16.0,
    q4=0.55,
    f5_hz=2.5,
    q5=0.90,
    f6_hz=4.0,
    q6=0.95,
    k=1.024,
    k_is_high_frequency_gain=True,
)
#: The Wb weightings by name.
WB_WEIGHTINGS = MappingProxyType({w.name: w for w in (WB_EN12299, WB_ISO2631)})
#: The weighting used unless another is asked for.
WB_DEFAULT = WB_EN12299.name
#: Q of the Butterworth band limits.
WB_BUTTERWORTH_Q = 1.0 / math.sqrt(2.0)
#: Envelope left of the slowest mode of the Wb filter when the transient is discarded.
WB_SETTLING_TOLERANCE = 1e-3


def _omega(f_hz: float) -> float:
    return 2.0 * math.pi * f_hz


def wb_parameters(weighting: str = WB_DEFAULT) -> WbWeighting:
    """The parameter set of the Wb weighting named ``weighting`` (a key of
    :data:`WB_WEIGHTINGS`: ``"en12299"`` or ``"iso2631"``)."""
    try:
        return WB_WEIGHTINGS[weighting]
    except (KeyError, TypeError):
        raise ParameterError(
            "comfort.wb_weighting", weighting, "must be one of " + ", ".join(WB_WEIGHTINGS)
        ) from None


def wb_sections(weighting: str = WB_DEFAULT) -> list[tuple[np.ndarray, np.ndarray, float, float]]:
    """The analogue Wb weighting (see :func:`wb_parameters`) as four second-order factors
    ``(zeros, poles, gain, f_prewarp_hz)`` in s (rad/s): high pass, low pass, transition,
    step. The product of their transfer functions is

    ``Hh = s^2 / (s^2 + sqrt2 w1 s + w1^2)``, ``Hl = w2^2 / (s^2 + sqrt2 w2 s + w2^2)``,
    ``Ht = (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2)``,
    ``Hs = Ks (1 + s/(Q5 w5) + s^2/w5^2) / (1 + s/(Q6 w6) + s^2/w6^2)``,

    Ks the step's low-frequency gain :attr:`WbWeighting.step_gain_low` (K for EN 12299,
    K w5^2/w6^2 for ISO 2631-4 / ISO 8041; 0.4 in both).
    """
    p = wb_parameters(weighting)
    w1, w2, w3, w4, w5, w6 = map(_omega, (p.f1_hz, p.f2_hz, p.f3_hz, p.f4_hz, p.f5_hz, p.f6_hz))
    q1 = WB_BUTTERWORTH_Q
    return [
        (np.zeros(2), arithmetic.roots([1.0, w1 / q1, w1 * w1]), 1.0, p.f1_hz),
        (np.zeros(0), arithmetic.roots([1.0, w2 / q1, w2 * w2]), w2 * w2, p.f2_hz),
        (np.array([-w3]), arithmetic.roots([1.0, w4 / p.q4, w4 * w4]), w4 * w4 / w3, p.f4_hz),
        (
            arithmetic.roots([1.0, w5 / p.q5, w5 * w5]),
            arithmetic.roots([1.0, w6 / p.q6, w6 * w6]),
            p.step_gain_low * (w6 / w5) ** 2,
            p.f6_hz,
        ),
    ]


def wb_response(f_hz, weighting: str = WB_DEFAULT) -> np.ndarray:
    """The analogue Wb weighting H(j 2 pi f) (complex, dimensionless) at ``f_hz``."""
    sections = wb_sections(weighting)
    s = 1j * 2.0 * np.pi * np.asarray(f_hz, dtype=np.float64)
    h = np.ones_like(s)
    for zeros, poles, gain, _ in sections:
        h = (
            h
            * gain
            * np.prod([s - z for z in zeros], axis=0)
            / np.prod([s - p for p in poles], axis=0)
        )
    return h


def wb_settling_s(weighting: str = WB_DEFAULT) -> float:
    """Settling time of the Wb filter (s): the time in which the envelope exp(-sigma t) of
    its slowest analogue mode (the 0.4 Hz high pass, sigma = w1/sqrt2, in both weightings)
    falls to :data:`WB_SETTLING_TOLERANCE`; 3.89 s. A weighted signal is evaluated from
    this time on."""
    return _wb_settling_s(wb_parameters(weighting).name)


@lru_cache(maxsize=None)
def _wb_settling_s(name: str) -> float:
    sigma = min(float(np.min(-poles.real)) for _, poles, _, _ in wb_sections(name))
    return math.log(1.0 / WB_SETTLING_TOLERANCE) / sigma
