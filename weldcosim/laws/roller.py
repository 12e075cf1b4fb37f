"""The paper's two-roller, two-potentiometer seam sensor (eq. 26 as corrected, docs/model.md §3.2).

The length potentiometer along O1J3 reads l, the angle potentiometer at O1
reads alpha = angle(O1J3, O1O2).  Corrected eq. (26b, c):

    e_2 = (l_s - l) - r_s (1 - cos e_3),   e_3 = alpha - pi/2

:func:`readings` is the sensor's geometry (the true errors -> what the
potentiometers read), :func:`errors_from_readings` is eq. (26) (readings ->
measured errors); :func:`noise` is potentiometer noise as a function of
(seed, time, channel) only, so that repeated reads and restored FMU states
give the same values; :func:`quantize` is the potentiometers' resolution.
Standard library only.
"""
from __future__ import annotations

import hashlib
import math
import struct

__all__ = ["readings", "errors_from_readings", "noise", "quantize", "measure"]


def readings(e_2: float, e_3: float, r_s: float, l_s: float) -> tuple[float, float]:
    """What the potentiometers read for true errors (e_2, e_3): the inverse of eq. (26b, c).

    Parameters
    ----------
    e_2 : float
        True lateral error [m].
    e_3 : float
        True heading error [rad].
    r_s : float
        Roller radius [m] (Table 2: 0.025 m).
    l_s : float
        Length from joint 3 to the roller's quarter point at zero error [m].

    Returns
    -------
    (l, alpha) : tuple of float
        Length potentiometer O1J3 [m], angle potentiometer angle(O1J3, O1O2) [rad].
    """
    return l_s - e_2 - r_s * (1.0 - math.cos(e_3)), e_3 + 0.5 * math.pi


def errors_from_readings(l: float, alpha: float, r_s: float, l_s: float) -> tuple[float, float]:
    """Eq. (26b, c) as corrected: the measured errors from the potentiometer readings.

    Parameters
    ----------
    l : float
        Length potentiometer O1J3 [m].
    alpha : float
        Angle potentiometer angle(O1J3, O1O2) [rad].
    r_s : float
        Roller radius [m].
    l_s : float
        Length from joint 3 to the roller's quarter point at zero error [m].

    Returns
    -------
    (e_2, e_3) : tuple of float
        Lateral error [m] and heading error [rad].
    """
    e_3 = alpha - 0.5 * math.pi
    return (l_s - l) - r_s * (1.0 - math.cos(e_3)), e_3


def noise(seed: int, t: float, channel: int) -> float:
    """A standard normal sample that depends only on (seed, t, channel).

    Box-Muller on two uniforms drawn from a hash of the arguments: no
    generator state, so reading an output twice, or after restoring an FMU
    state, gives the same value.

    Parameters
    ----------
    seed : int
        The generator's seed.
    t : float
        Time of the sample [s] (rounded to 1 ns).
    channel : int
        Which potentiometer (0: length, 1: angle).

    Returns
    -------
    float
        A sample of N(0, 1).
    """
    digest = hashlib.blake2b(struct.pack("<qqq", int(seed), round(t * 1e9), int(channel)), digest_size=16).digest()
    a, b = struct.unpack("<QQ", digest)
    u1 = (a + 1.0) / 18446744073709551617.0       # in (0, 1]
    u2 = b / 18446744073709551616.0
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


def quantize(x: float, q: float) -> float:
    """Round to the resolution ``q`` (0: no quantization).

    Parameters
    ----------
    x : float
        The value (any unit).
    q : float
        The resolution, same unit (>= 0).

    Returns
    -------
    float
    """
    return q * round(x / q) if q > 0.0 else x


def measure(e_2: float, e_3: float, t: float, p: dict) -> tuple[float, float, float, float]:
    """The whole sensor: true errors -> readings with noise and quantization -> eq. (26).

    Parameters
    ----------
    e_2 : float
        True lateral error [m].
    e_3 : float
        True heading error [rad].
    t : float
        Time [s] (the noise is a function of it).
    p : dict
        r_s, l_s, sigma_l [m], sigma_alpha [rad], q_l [m], q_alpha [rad], seed.

    Returns
    -------
    (e_2, e_3, l, alpha) : tuple of float
        Measured lateral [m] and heading [rad] errors, and the readings they come from [m, rad].
    """
    l, alpha = readings(e_2, e_3, p["r_s"], p["l_s"])
    l = quantize(l + p["sigma_l"] * noise(p["seed"], t, 0), p["q_l"])
    alpha = quantize(alpha + p["sigma_alpha"] * noise(p["seed"], t, 1), p["q_alpha"])
    m_2, m_3 = errors_from_readings(l, alpha, p["r_s"], p["l_s"])
    return m_2, m_3, l, alpha
