"""Exact numbers: the model holds every time, value and bound as a ``Fraction``.

A JSON number means its exact decimal value (``0.1`` is 1/10); a string holds an
exact rational (``"9/10"``). Floats given through the API are read the way they
print (``0.1`` -> 1/10), which is what a person typing them means.
"""

from __future__ import annotations

import math
import re
from decimal import Decimal
from fractions import Fraction

from fesinc.errors import ModelError

NumberLike = int | float | str | Fraction | Decimal

_RATIONAL = re.compile(r"^\s*[-+]?(\d+(\.\d*)?|\.\d+)([eE][-+]?\d+)?(\s*/\s*\d+)?\s*$")


MAX_MAGNITUDE = 10**15
"""The largest magnitude a number given to fesinc may have: beyond it the float solvers
lose every digit that matters (and beyond 1.8e308 they overflow), so it is refused."""


def to_fraction(value: object, where: str = "value") -> Fraction:
    """Convert a number-like to an exact ``Fraction``, rejecting NaN, infinities, bools and
    magnitudes above :data:`MAX_MAGNITUDE`."""
    x = _to_fraction(value, where)
    if abs(x) > MAX_MAGNITUDE:
        raise ModelError(f"{_short(value)} is too large: numbers must lie within ±1e15",
                         where=where)
    return x


def _short(value: object) -> str:
    """A readable name for a too-large number: as typed when short, else its magnitude."""
    text = value if isinstance(value, str) else str(value)
    if len(text) <= 24:
        return text
    if isinstance(value, Fraction | int):
        digits = len(str(abs(int(value))))
        return f"{'-' if value < 0 else ''}a number of about 1e{digits - 1}"
    return f"{text[:12]}… ({len(text)} characters)"


def _to_fraction(value: object, where: str) -> Fraction:
    if isinstance(value, bool):
        raise ModelError(f"expected a number, got {value!r}", where=where)
    if isinstance(value, Fraction):
        return value
    if isinstance(value, int):
        return Fraction(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ModelError(f"expected a finite number, got {value!r}", where=where)
        return Fraction(repr(value))
    if isinstance(value, Decimal):
        if not value.is_finite():
            raise ModelError(f"expected a finite number, got {value!r}", where=where)
        return Fraction(value)
    if isinstance(value, str):
        if not _RATIONAL.match(value):
            raise ModelError(f"expected a number or a rational like \"9/10\", got {value!r}",
                             where=where)
        if "/" in value:
            num, den = value.split("/")
            d = Fraction(den.strip())
            if d == 0:
                raise ModelError(f"zero denominator in {value!r}", where=where)
            return Fraction(num.strip()) / d
        return Fraction(value.strip())
    raise ModelError(f"expected a number, got {type(value).__name__} {value!r}", where=where)


def is_decimal(value: Fraction) -> bool:
    """True when ``value`` has a finite decimal expansion (denominator 2^a 5^b)."""
    d = value.denominator
    for p in (2, 5):
        while d % p == 0:
            d //= p
    return d == 1


def decimal_text(value: Fraction) -> str:
    """The exact decimal text of a terminating fraction (``is_decimal`` must hold)."""
    if value.denominator == 1:
        return str(value.numerator)
    d = value.denominator
    k = 0
    while 10**k % d:
        k += 1
    scaled = value.numerator * (10**k // d)
    sign = "-" if scaled < 0 else ""
    digits = str(abs(scaled)).rjust(k + 1, "0")
    return f"{sign}{digits[:-k]}.{digits[-k:]}".rstrip("0").rstrip(".")


def fraction_text(value: Fraction) -> str:
    """Human text: exact decimal where it terminates, else ``p/q``."""
    return decimal_text(value) if is_decimal(value) else f"{value.numerator}/{value.denominator}"


def simplest_between(lo: Fraction, hi: Fraction) -> Fraction:
    """The rational with the smallest denominator in ``[lo, hi]`` (Stern–Brocot descent).

    Used to turn a float solver's answer into the exact value it stands for
    (0.7999999999999998 with a tolerance of 1e-9 becomes 4/5). The descent runs
    on plain integers: float backends snap thousands of values per call.
    """
    if lo > hi:
        raise ValueError("empty interval")
    if lo <= 0 <= hi:
        return Fraction(0)
    if hi < 0:
        return -simplest_between(-hi, -lo)
    p, q = _simplest(lo.numerator, lo.denominator, hi.numerator, hi.denominator)
    return Fraction(p, q)


def _simplest(a: int, b: int, c: int, d: int) -> tuple[int, int]:
    """Numerator and denominator of the simplest rational in ``[a/b, c/d]`` (0 < a/b <= c/d).

    Continued fractions: the common integer part, then the reciprocals of the
    fractional parts (convergents accumulated in ``h``/``k``).
    """
    h0, h1, k0, k1 = 0, 1, 1, 0  # convergent matrix [[h1, h0], [k1, k0]]
    while True:
        fl = a // b
        if fl * b == a or (fl + 1) * d <= c:
            term = fl if fl * b == a else fl + 1
            return term * h1 + h0, term * k1 + k0
        # lo and hi share the integer part fl: descend on 1/(hi - fl) <= y <= 1/(lo - fl)
        h0, h1 = h1, fl * h1 + h0
        k0, k1 = k1, fl * k1 + k0
        a, b, c, d = d, c - fl * d, b, a - fl * b


def simplest_near(x: float | Fraction, tolerance: Fraction) -> Fraction:
    """``simplest_between(x - tolerance, x + tolerance)`` on integers, for snapping solver floats.

    Same answer as :func:`simplest_between`, without building intermediate fractions.
    """
    n, d = x.as_integer_ratio()
    tn, td = tolerance.numerator, tolerance.denominator
    # [x - tol, x + tol] = [(n*td - tn*d) / (d*td), (n*td + tn*d) / (d*td)]
    den = d * td
    lo, hi = n * td - tn * d, n * td + tn * d
    if lo <= 0 <= hi:
        return Fraction(0)
    if hi < 0:
        p, q = _simplest(-hi, den, -lo, den)
        return Fraction(-p, q)
    p, q = _simplest(lo, den, hi, den)
    return Fraction(p, q)
