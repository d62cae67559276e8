"""Derives the polynomial coefficients of firmware_sim::approx (needs only mpmath).

    python3 firmware-sim/tools/fit_approx.py

Each fit is a Chebyshev fit (mpmath.chebyfit: interpolation at Chebyshev nodes, close to the
minimax polynomial) of the smooth remainder r of atan or asin after its first term, computed
with 40 digits (f(t) = t + t^3 r(t^2) on the reduced interval); the script prints
the fit's own error (exact arithmetic) and the coefficients rounded to f32, lowest degree first,
as the shortest decimals that round to them. The error of the f32 evaluation is measured by the
tests of approx.rs.
"""

import struct

import mpmath as mp

mp.mp.dps = 40


TAN_PI_8_SQUARED = mp.tan(mp.pi / 8) ** 2


def atan_remainder(s):
    """(atan(t) - t) / t^3 at s = t^2: atan(u) = u + u^3 r(u^2) for |u| <= tan(pi/8)."""
    if s == 0:
        return mp.mpf(-1) / 3
    t = mp.sqrt(s)
    return (mp.atan(t) - t) / (s * t)


def asin_remainder(s):
    """(asin(z) - z) / z^3 at s = z^2: asin(z) = z + z^3 r(z^2) for |z| <= 1/2."""
    if s == 0:
        return mp.mpf(1) / 6
    z = mp.sqrt(s)
    return (mp.asin(z) - z) / (s * z)


def f32_literal(c):
    """The shortest decimal that rounds to the f32 nearest to c."""
    bits = struct.pack("<f", float(c))
    value = struct.unpack("<f", bits)[0]
    for digits in range(1, 12):
        text = f"{value:.{digits}e}"
        if struct.pack("<f", float(text)) == bits:
            mantissa, exponent = text.split("e")
            return f"{float(text):.{max(0, digits - int(exponent))}f}"
    raise ValueError(c)


for name, f, interval, terms in [
    ("ATAN", atan_remainder, [0, TAN_PI_8_SQUARED], 5),
    ("ASIN", asin_remainder, [0, mp.mpf(1) / 4], 6),
]:
    coefficients, error = mp.chebyfit(f, interval, terms, error=True)
    reach = mp.sqrt(interval[1]) ** 3
    print(
        f"{name}: {terms} terms on [0, {mp.nstr(interval[1], 6)}], error of r {mp.nstr(error, 3)}, "
        f"of t + t^3 r(t^2) {mp.nstr(error * reach, 3)}"
    )
    print(", ".join(f32_literal(c) for c in reversed(coefficients)))
