"""Numbers to text in bulk: every writer's numbers go through here.

A whole array is rounded to a fixed number of decimals and its integer and fractional parts are
looked up as ASCII in small digit tables, row by row of a character matrix; the unused cells
(leading blanks, trailing zeros) are then dropped.
No `-0`, no exponent, no trailing zeros, and the same array always gives the same bytes.
"""

from __future__ import annotations

from functools import cache

import numpy as np


def join(values, decimals: int, item_sep: str = " ", row_sep: str = ", ") -> str:
    """Format `values` (scalar, (K,) or (K, D)): items of a row joined by `item_sep`, rows by `row_sep`."""
    array = np.asarray(values, float)
    width = array.shape[-1] if array.ndim > 1 else 1
    flat = array.ravel()
    if flat.size == 0:
        return ""
    if not np.isfinite(flat).all():
        raise ValueError("cannot format NaN or infinity")
    if flat.size <= SMALL:
        return _join_small(flat.tolist(), decimals, width, item_sep, row_sep)
    scaled = np.rint(flat * 10.0**decimals)
    magnitude = np.abs(scaled)
    top = float(magnitude.max())
    whole_digits = len(str(int(top // 10**decimals)))
    integer = np.int32 if top < 2**31 else np.int64
    q = magnitude.astype(integer)
    whole = (magnitude // 10**decimals).astype(integer)
    frac = q - whole * integer(10**decimals)
    sep_width = max(len(item_sep), len(row_sep))
    count = len(flat)
    matrix = np.empty((count, 1 + whole_digits + (1 + decimals if decimals else 0) + sep_width), np.uint8)  # every cell is written
    np.multiply(scaled < 0, ord("-"), out=matrix[:, 0], dtype=np.uint8)  # rounded to zero is not negative
    cut = 1 + whole_digits
    if whole_digits <= 4:  # the common case: a table lookup per number
        matrix[:, 1:cut] = _whole_table(whole_digits)[whole]
    else:
        matrix[:, 1:cut] = _digits(whole, whole_digits, leading_zeros=False)
    if decimals:
        matrix[:, cut : cut + 1 + decimals] = _fraction_table(decimals)[frac] if decimals <= 5 else _fraction_digits(frac, decimals)
    separators = np.zeros((width, sep_width), np.uint8)  # after each item of a row, and after the row
    separators[:-1, : len(item_sep)] = np.frombuffer(item_sep.encode(), np.uint8)
    separators[-1, : len(row_sep)] = np.frombuffer(row_sep.encode(), np.uint8)
    matrix[:, -sep_width:] = np.tile(separators, (count // width, 1))
    matrix[-1, -sep_width:] = 0
    return matrix.tobytes().translate(None, b"\0").decode("ascii")


def _digits(values, width: int, leading_zeros: bool) -> np.ndarray:
    """Decimal digits of non-negative integers as ASCII, right-aligned in `width` columns; with
    `leading_zeros` False the leading zeros are blank (0 bytes), except a lone 0."""
    out = np.zeros((len(values), width), np.uint8)
    rest = values.copy()
    for k in range(width - 1, -1, -1):
        rest, digit = np.divmod(rest, 10)
        out[:, k] = digit + ord("0")
    if not leading_zeros:
        significant = np.maximum.accumulate(out[:, :-1] != ord("0"), axis=1)
        out[:, :-1][~significant] = 0
    return out


def _fraction_digits(frac, decimals: int) -> np.ndarray:
    """`.ddd` with the trailing zeros blank (all blank for a zero fraction)."""
    digits = _digits(frac, decimals, leading_zeros=True)
    significant = np.flip(np.maximum.accumulate(np.flip(digits != ord("0"), axis=1), axis=1), axis=1)
    digits[~significant] = 0
    return np.column_stack([np.where(significant[:, 0], ord("."), 0).astype(np.uint8), digits])


@cache
def _whole_table(width: int) -> np.ndarray:
    return _digits(np.arange(10**width), width, leading_zeros=False)


@cache
def _fraction_table(decimals: int) -> np.ndarray:
    return _fraction_digits(np.arange(10**decimals), decimals)


SMALL = 64  # below this many numbers, plain Python beats numpy's per-call overhead


def _join_small(values, decimals, width, item_sep, row_sep) -> str:
    """The same digits as the numpy path (the same rounding of the same product), one by one."""
    scale, factor = 10**decimals, 10.0**decimals
    parts = []
    for k, x in enumerate(values):
        q = round(x * factor)
        whole, frac = divmod(abs(q), scale)
        frac_text = f"{frac:0{decimals}d}".rstrip("0") if decimals else ""
        parts.append(("-" if q < 0 else "") + str(whole) + (f".{frac_text}" if frac_text else ""))
        if k < len(values) - 1:
            parts.append(row_sep if k % width == width - 1 else item_sep)
    return "".join(parts)


def number(value, decimals: int) -> str:
    """One number, formatted as `join` would."""
    return join([value], decimals)
