"""Branch-free elementary functions for the lane kernel of :mod:`contour_env.engine.lanes` (numba).

The C library's ``sin``, ``cos``, ``tanh``, ``expm1`` and ``pow`` are opaque calls: a loop
that calls them cannot be vectorised, and they took about two thirds of the scalar kernel's
time (docs/speed.md, "Where the time goes"). These versions are straight-line floating-point
code (no calls, no branches: selects only), which numba inlines and LLVM vectorises across a
loop over episodes:

* :func:`sincos`: FreeBSD msun's (fdlibm) Cody-Waite reduction by pi/2 (first and second
  round, ~118 bits) and its ``__kernel_sin`` / ``__kernel_cos`` minimax polynomials; the
  quadrant picked by selects. Exact reduction while ``|x| < 1.6e6`` rad (33-bit parts of pi/2);
* :func:`expm1`: ``x = k ln2 + r``, ``|r| <= ln2 / 2``, a degree-13 Taylor polynomial of
  ``expm1(r)`` (truncation < 1e-17 relative) in Estrin's scheme, ``2**k`` built from its bits;
  the argument is clamped to ``[-700, 700]`` (``expm1(-700) = -1`` in double precision);
* :func:`tanh`: ``-t / (t + 2)`` with ``t = expm1(-2 |x|)``, the sign restored;
* :func:`log`: fdlibm's ``e_log.c`` (``x = 2**k (1 + f)``, ``s = f / (2 + f)``, its Lg1..Lg7
  polynomial); :func:`powpos` ``(a, p) = a**p`` for ``a >= 0`` as ``exp(p log a)``.

They are not correctly rounded; ``tests/test_fastmath.py`` measures them against the C library
(sin, cos within 1 ulp; expm1, tanh within 3; log within 1; powpos within 8 over the exponents
and bases the controllers use). NaN propagates (every clamp is written so that a NaN passes).
"""

from __future__ import annotations

from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from contour_env.engine.notice import engine_sources as _engine_sources
from contour_env.engine.notice import refresh_cache as _refresh_cache

__all__ = ["sincos", "expm1", "tanh", "log", "exp", "powpos", "fma"]

# pi/2 in parts (fdlibm e_rem_pio2.c): 33-bit heads, so fn * part is exact for |fn| < 2**20.
_INVPIO2 = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_2T = 2.02226624879595063154e-21
# fdlibm k_sin.c
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
# fdlibm k_cos.c
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11
# ln 2 in two parts (fdlibm)
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_INVLN2 = 1.44269504088896338700e00
# fdlibm e_log.c
_LG1 = 6.666666666666735130e-01
_LG2 = 3.999999999940941908e-01
_LG3 = 2.857142874366239149e-01
_LG4 = 2.222219843214978396e-01
_LG5 = 1.818357216161805012e-01
_LG6 = 1.531383769920937332e-01
_LG7 = 1.479819860511658591e-01
_SQRT2 = 1.4142135623730951
# 1 / n!
_F2 = 1.0 / 2.0
_F3 = 1.0 / 6.0
_F4 = 1.0 / 24.0
_F5 = 1.0 / 120.0
_F6 = 1.0 / 720.0
_F7 = 1.0 / 5040.0
_F8 = 1.0 / 40320.0
_F9 = 1.0 / 362880.0
_F10 = 1.0 / 3628800.0
_F11 = 1.0 / 39916800.0
_F12 = 1.0 / 479001600.0
_F13 = 1.0 / 6227020800.0
_INF = float("inf")


@intrinsic
def _f2i(typingctx, x):
    """The bits of a double as int64."""
    sig = types.int64(types.float64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return sig, codegen


@intrinsic
def _i2f(typingctx, i):
    """The double with the bits of an int64."""
    sig = types.float64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return sig, codegen


@njit(cache=True, inline="always")
def _pow2(k):
    """2.0 ** k for an int64 -1022 <= k <= 1023."""
    return _i2f((k + 1023) << 52)


@njit(cache=True, inline="always")
def sincos(x):
    """(sin x, cos x) with one range reduction; no branches."""
    fn = round(x * _INVPIO2)
    ffn = float(fn)
    t = x - ffn * _PIO2_1
    w = ffn * _PIO2_2
    r = t - w
    w = ffn * _PIO2_2T - ((t - r) - w)
    y0 = r - w
    y1 = (r - y0) - w
    z = y0 * y0
    ww = z * z
    rs = _S2 + z * (_S3 + z * _S4) + z * ww * (_S5 + z * _S6)
    v = z * y0
    ks = y0 - ((z * (0.5 * y1 - v * rs) - y1) - v * _S1)
    rc = z * (_C1 + z * (_C2 + z * _C3)) + ww * ww * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    w1 = 1.0 - hz
    kc = w1 + (((1.0 - w1) - hz) + (z * rc - y0 * y1))
    n = fn & 3
    odd = (n & 1) == 1
    s = kc if odd else ks
    c = ks if odd else kc
    s = -s if (n & 2) == 2 else s
    c = -c if ((n + 1) & 2) == 2 else c
    return s, c


@njit(cache=True, inline="always")
def _expm1_reduced(r):
    # r + r^2/2! + ... + r^13/13!, Estrin's scheme.
    r2 = r * r
    r4 = r2 * r2
    r8 = r4 * r4
    a = _F2 + r * _F3
    b = _F4 + r * _F5
    c = _F6 + r * _F7
    d = _F8 + r * _F9
    e = _F10 + r * _F11
    f = _F12 + r * _F13
    lo = (a + r2 * b) + r4 * (c + r2 * d)
    hi = e + r2 * f
    return r + r2 * (lo + r8 * hi)


@njit(cache=True, inline="always")
def expm1(x):
    """exp(x) - 1, accurate for small |x|; x clamped to [-700, 700]."""
    x = -700.0 if x < -700.0 else x
    x = 700.0 if x > 700.0 else x
    k = round(x * _INVLN2)
    fk = float(k)
    r = (x - fk * _LN2_HI) - fk * _LN2_LO
    p = _expm1_reduced(r)
    two_k = _pow2(k)
    return two_k * p + (two_k - 1.0)


@njit(cache=True, inline="always")
def exp(x):
    """exp(x); 0 below -708, inf above 709."""
    xc = -708.0 if x < -708.0 else x
    xc = 709.0 if xc > 709.0 else xc
    k = round(xc * _INVLN2)
    fk = float(k)
    r = (xc - fk * _LN2_HI) - fk * _LN2_LO
    y = _pow2(k) * (1.0 + _expm1_reduced(r))
    y = 0.0 if x < -708.0 else y
    return _INF if x > 709.0 else y


@njit(cache=True, inline="always")
def tanh(x):
    """tanh x = -t / (t + 2), t = expm1(-2 |x|), sign restored."""
    ax = abs(x)
    ax = 22.0 if ax > 22.0 else ax
    t = expm1(-2.0 * ax)
    y = -t / (t + 2.0)
    return -y if x < 0.0 else y


@intrinsic
def fma(typingctx, x, y, z):
    """Fused multiply-add x * y + z with one rounding (llvm.fma; vectorises). The scalar kernel's
    2x2 inverse uses it as OpenBLAS's AVX kernels do."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d]))
        return builder.call(fn, args)

    return sig, codegen


@njit(cache=True, inline="always")
def _log_parts(x):
    """log x = a + b for a normal x > 0: a = k ln2_hi exactly, |b| < 0.35 (fdlibm e_log.c)."""
    bits = _f2i(x)
    k = (bits >> 52) - 1023
    m = _i2f((bits & 0x000FFFFFFFFFFFFF) | 0x3FF0000000000000)
    big = m > _SQRT2
    m = 0.5 * m if big else m
    k = k + 1 if big else k
    f = m - 1.0
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * (_LG2 + w * (_LG4 + w * _LG6))
    t2 = z * (_LG1 + w * (_LG3 + w * (_LG5 + w * _LG7)))
    rr = t2 + t1
    hfsq = 0.5 * f * f
    dk = float(k)
    return dk * _LN2_HI, (f - (hfsq - s * (hfsq + rr))) + dk * _LN2_LO


@njit(cache=True, inline="always")
def log(x):
    """Natural logarithm for x >= 0 (fdlibm e_log.c without its branches)."""
    a, b = _log_parts(x)
    y = a + b
    y = -_INF if x == 0.0 else y
    y = x if x == _INF else y
    return x if x != x else y


@njit(cache=True, inline="always")
def powpos(a, p):
    """a ** p for a >= 0 as exp(p log a), the product p log a carried in two doubles."""
    la, lb = _log_parts(a)
    ph = p * la
    pl = fma(p, la, -ph) + p * lb
    y0 = ph + pl
    yc = -708.0 if y0 < -708.0 else y0
    yc = 709.0 if yc > 709.0 else yc
    k = round(yc * _INVLN2)
    fk = float(k)
    r = ((ph - fk * _LN2_HI) + pl) - fk * _LN2_LO
    y = _pow2(k) * (1.0 + _expm1_reduced(r))
    y = 0.0 if y0 < -708.0 else y
    y = _INF if y0 > 709.0 else y
    # a = 0: 0 for p > 0, inf for p < 0; a = inf the reverse; nan propagates; p = 0: 1.
    zero_or_inf = _INF if p < 0.0 else 0.0
    y = zero_or_inf if a == 0.0 else y
    y = (0.0 if p < 0.0 else _INF) if a == _INF else y
    y = a if a != a else y
    return 1.0 if p == 0.0 else y


# A change in this file or a file its kernels call drops their numba cache (engine.notice).
_refresh_cache(globals(), _engine_sources("fastmath.py"))
