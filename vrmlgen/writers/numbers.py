"""Numbers to text in bulk: every writer's numbers go through here.

A whole array is rounded to a fixed number of decimals and its integer and fractional parts are
looked up as ASCII in small digit tables, row by row of a character matrix; the unused cells
(leading blanks, trailing zeros) are then dropped.
No `-0`, no exponent, no trailing zeros, and the same array always gives the same bytes.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from ..errors import ExportError

LIMIT = 1e12  # no number beyond it is written: viewers hold coordinates as 32-bit floats long before


def join(values, decimals: int, item_sep: str = " ", row_sep: str = ", ") -> str:
    """Format `values` (scalar, (K,) or (K, D)): items of a row joined by `item_sep`, rows by `row_sep`."""
    array = np.asarray(values, float)
    if 0 < array.size <= SMALL:
        _check_range(array.ravel())
        return _join_small(array.ravel().tolist(), decimals, row_width(array), item_sep, row_sep)
    return join_all([array], decimals, item_sep, row_sep)[0]


def join_all(values, decimals: int, item_sep: str = " ", row_sep: str = ", ") -> list[str]:
    """`join` of each of `values` (arrays of one row width), formatted together: one character
    matrix of all their numbers, in which each value's last separator is a \x01 to split at."""
    arrays = [np.asarray(v, float) for v in values]
    sizes = np.array([a.size for a in arrays])
    if not sizes.any():
        return [""] * len(arrays)
    separators = _separators(item_sep, row_sep, row_width(arrays[0]))
    matrix = cells(np.concatenate([a.ravel() for a in arrays]), decimals, spare=separators.shape[1])  # NaN and infinity raise
    cut = matrix.shape[1] - separators.shape[1]
    matrix.reshape(-1, len(separators), matrix.shape[1])[:, :, cut:] = separators
    ends = np.cumsum(sizes)[sizes > 0] - 1
    matrix[ends, cut:] = 0
    matrix[ends, cut] = 1
    texts = iter(matrix.tobytes().translate(None, b"\0").decode("ascii").split("\x01"))
    return [next(texts) if size else "" for size in sizes]


def row_width(array: np.ndarray) -> int:
    """The numbers in a row of `join`'s values."""
    return array.shape[-1] if array.ndim > 1 else 1


def _check_range(flat: np.ndarray) -> None:
    if flat.size and not (np.abs(flat).max() <= LIMIT):  # also false for NaN
        bad = flat[~(np.abs(flat) <= LIMIT)][0]
        raise ExportError(f"cannot write the number {bad:g}: expected finite numbers of magnitude at most {LIMIT:g}")


@cache
def _separators(item_sep: str, row_sep: str, width: int) -> np.ndarray:
    """(width, W) ASCII: what follows each item of a row, the last row the row's end; blank-padded."""
    separators = np.zeros((width, max(len(item_sep), len(row_sep))), np.uint8)
    separators[:-1, : len(item_sep)] = np.frombuffer(item_sep.encode(), np.uint8)
    separators[-1, : len(row_sep)] = np.frombuffer(row_sep.encode(), np.uint8)
    return separators


def cells(values, decimals: int, spare: int = 0) -> np.ndarray:
    """The character matrix of `join`: row k holds the ASCII text of the k-th number of `values`
    (flattened) as `join` writes it, padded with 0 bytes (blank cells, to be deleted); the last
    `spare` columns are left for the caller to fill (separators; their content is undefined)."""
    flat = np.asarray(values, float).ravel()
    _check_range(flat)
    scaled = np.rint(flat * 10.0**decimals)
    magnitude = np.abs(scaled)
    top = float(magnitude.max()) if flat.size else 0.0
    whole_digits = len(str(int(top // 10**decimals)))
    integer = np.int32 if max(top, 10**decimals) < 2**31 else np.int64  # 10**decimals, the divisor, too
    whole, frac = np.divmod(magnitude.astype(integer), integer(10**decimals))
    cut = 1 + whole_digits
    whole_table = _signed_whole_table(whole_digits) if whole_digits <= 4 else None  # the common case: sign and digits in one lookup
    sections = []  # (column, table, index) of the fraction: its characters are the table's row `index`
    if decimals and decimals <= 3:
        sections.append((cut, _fraction_words(decimals), frac))
    elif decimals and decimals <= 10:  # the first digits (with the point), then the last ones
        low_digits = decimals // 2
        high, low = np.divmod(frac, integer(10**low_digits))
        high_table, low_table = _split_fraction_tables(decimals - low_digits, low_digits)
        sections.append((cut, high_table, high + (low == 0) * integer(10 ** (decimals - low_digits))))
        sections.append((cut + 1 + decimals - low_digits, low_table, low))
    width = cut + (1 + decimals if decimals else 0)
    reach = max([width, whole_table.itemsize if whole_table is not None else 0] + [c + table.itemsize for c, table, _ in sections])
    pad = max(0, reach - width - spare)  # blank columns for the last word to spill into
    matrix = np.empty((len(flat), width + pad + spare), np.uint8)
    # left to right: a word's spill beyond its section is overwritten by the next section
    if whole_table is not None:
        _put(matrix, 0, whole_table, whole + (scaled < 0) * integer(10**whole_digits))
    else:
        np.multiply(scaled < 0, ord("-"), out=matrix[:, 0], dtype=np.uint8)  # rounded to zero is not negative
        matrix[:, 1:cut] = _digits(whole, whole_digits, leading_zeros=False)
    if decimals > 10:
        matrix[:, cut:width] = _fraction_digits(frac, decimals)
    for column, table, index in sections:
        _put(matrix, column, table, index)
    matrix[:, width : width + pad] = 0
    return matrix


def _put(matrix, column: int, words, index) -> None:
    """Write the words `words[index]` into each row of `matrix` from `column` on."""
    matrix[:, column : column + words.itemsize].view(words.dtype)[:, 0] = words.take(index)


def _words(table: np.ndarray) -> np.ndarray:
    """The rows of a character table as one word each (4 or 8 bytes, padded with 0 bytes): a lookup
    of one word per number is many times faster than one of a short row."""
    word = 4 if table.shape[1] <= 4 else 8
    padded = np.zeros((len(table), word), np.uint8)
    padded[:, : table.shape[1]] = table
    return padded.view(np.uint32 if word == 4 else np.uint64).ravel()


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


@cache
def _fraction_words(decimals: int) -> np.ndarray:
    return _words(_fraction_table(decimals))


@cache
def _signed_whole_table(width: int) -> np.ndarray:
    """Words of `_words`: the digits of 0 to 10**width - 1 after a blank, then after a minus sign."""
    digits = np.tile(_whole_table(width), (2, 1))
    sign = np.repeat(np.array([0, ord("-")], np.uint8), 10**width)
    return _words(np.column_stack([sign, digits]))


@cache
def _split_fraction_tables(high_digits: int, low_digits: int) -> tuple[np.ndarray, np.ndarray]:
    """Words of `_words` for a fraction of `high_digits + low_digits` decimals split into its first
    and last digits: `.hhh` in full (rows 0 to 10**high_digits - 1, for a non-zero last part), then
    with its trailing zeros blank (the next rows, for a zero last part); and the last digits with
    their trailing zeros blank (all blank for 0)."""
    high = _fraction_digits(np.arange(10**high_digits), high_digits)
    full = high.copy()
    full[:, 0] = ord(".")
    full[:, 1:] = _digits(np.arange(10**high_digits), high_digits, leading_zeros=True)
    return _words(np.concatenate([full, high])), _words(_fraction_digits(np.arange(10**low_digits), low_digits)[:, 1:])


SMALL = 32  # up to this many numbers, plain Python beats numpy's per-call overhead (about 20 µs a call)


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
