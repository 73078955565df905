"""Numbers to text in bulk: every writer's numbers go through here.

A whole array is rounded to a fixed number of decimals and written digit by digit into a
character matrix with numpy; the unused cells (leading blanks, trailing zeros) are then dropped.
No `-0`, no exponent, no trailing zeros, and the same array always gives the same bytes.
"""

from __future__ import annotations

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
    negative = scaled < 0
    rest = np.abs(scaled).astype(np.int32 if np.abs(scaled).max() < 2**31 else np.int64)  # int32 divides fast
    digits = []  # least significant first
    while True:
        rest, digit = np.divmod(rest, 10)
        digits.append(digit.astype(np.uint8))
        if len(digits) > decimals and not rest.any():
            break
    digits.reverse()  # most significant first; the last `decimals` are the fraction
    n_int = len(digits) - decimals
    sep_width = max(len(item_sep), len(row_sep))
    count = len(flat)
    matrix = np.zeros((count, 1 + len(digits) + 1 + sep_width), np.uint8)
    zero = scaled == 0
    matrix[:, 0] = np.where(negative & ~zero, ord("-"), 0)
    leading = np.ones(count, bool)  # still inside the leading zeros of the integer part
    for k in range(n_int):
        d = digits[k]
        leading &= (d == 0) & (k < n_int - 1)
        matrix[:, 1 + k] = np.where(leading, 0, d + ord("0"))
    fraction = np.stack(digits[n_int:], axis=1) if decimals else np.zeros((count, 0), np.uint8)
    significant = np.flip(np.maximum.accumulate(np.flip(fraction, axis=1) != 0, axis=1), axis=1)
    matrix[:, 1 + n_int] = np.where(significant[:, 0], ord("."), 0) if decimals else 0
    matrix[:, 2 + n_int : 2 + n_int + decimals] = np.where(significant, fraction + ord("0"), 0)
    row_end = (np.arange(count) % width) == width - 1
    for c in range(sep_width):
        item = ord(item_sep[c]) if c < len(item_sep) else 0
        row = ord(row_sep[c]) if c < len(row_sep) else 0
        matrix[:, -sep_width + c] = np.where(row_end, row, item)
    matrix[-1, -sep_width:] = 0
    return matrix[matrix != 0].tobytes().decode("ascii")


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
