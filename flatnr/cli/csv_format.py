"""The CSV of a run (``simulate --csv``): its columns (:func:`columns`) and their text
(:func:`format_csv`).

The cells are formatted by hand, vectorised, as no library at hand does: numpy and the
standard library format one float at a time, two to three times slower for the 1.1
million cells of a §V run. Each cell is the correctly rounded 17-significant-digit decimal
of the sample without trailing zeros (``1.5e+00``, ``-3.0000000000000001e-03``), so that
reading it back gives the same float.
"""

import functools

import numpy as np

REFERENCE_COLUMNS = ("rx", "ry")
"""CSV names of the components of a planar reference r(t) (r1, r2, … otherwise)."""
CHUNK = 4096
"""Rows that :func:`format_csv` formats at a time (its arrays stay in the cache)."""
_EXTENDED = np.finfo(np.longdouble).nmant >= 63
"""Whether long double has the 64-bit significand that :func:`format_csv`'s vectorised
path needs (x86-64 Linux); otherwise the cells are Python's repr, one at a time."""


def columns(result):
    """The CSV columns of a simulation, ``{name: samples}``: t, the states, the inputs
    that are not states (an input of z, e.g. the unicycle's v, appears once), r (rx, ry
    when planar, else r1, r2, …), error; a name already taken gets the prefix ``input_``,
    ``reference_`` or ``tracking_``."""
    table = {"t": result.t} | dict(zip(result.z_names, result.z.T, strict=True))
    inputs = [(name, values) for name, values in zip(result.input_names, result.inputs.T,
                                                      strict=True) if name not in table]
    m = result.r.shape[1]
    names = REFERENCE_COLUMNS if m == 2 else tuple(f"r{i}" for i in range(1, m + 1))
    for role, items in (("input", inputs), ("reference", zip(names, result.r.T, strict=True)),
                        ("tracking", [("error", result.error)])):
        for name, values in items:
            table[f"{role}_{name}" if name in table else name] = values
    return table


def _words(texts):
    """Each text (at most 4 ASCII characters) as one little-endian uint32, NUL-padded."""
    return np.frombuffer(b"".join(text.encode().ljust(4, b"\0") for text in texts), dtype="<u4")


@functools.cache
def _tables():
    """The lookup tables of :func:`_cells`: 10^n in long double for n = -400 … 400; the
    4-digit groups 0000 … 9999 in full and without trailing zeros; "e±XX[X]" in two words."""
    powers = np.array([f"1e{n}" for n in range(-400, 401)], dtype=np.longdouble)
    exponents = [f"e{k:+03d}" for k in range(-400, 401)]
    return (powers, _words(f"{g:04d}" for g in range(10000)),
            _words(f"{g:04d}".rstrip("0") for g in range(10000)),
            _words(e[:4] for e in exponents), _words(e[4:] for e in exponents))


def _cells(values, separators):
    """The finite float64 ``values`` (1-D) as text, each cell followed by its separator.

    Each value x is D·10^(k-16) with D the 17-digit integer nearest to |x|·10^(16-k),
    10^k <= |x| < 10^(k+1), computed in long double (64-bit significand): its relative
    error is at most 2^-63, so |D - |x|·10^(16-k)| <= 0.511 while half the gap from x to
    its neighbouring floats is at least 0.555 units of D (|x| >= 10^k, ulp >= |x|·2^-53),
    hence the decimal reads back as x. Cells are laid out in 7 words with NUL padding:
    sign, leading digit, "."; four groups of 4 digits; the exponent; the separator.
    """
    powers, full, stripped, exponent_head, exponent_tail = _tables()
    magnitude = np.abs(values)
    zero = magnitude == 0
    magnitude[zero] = 1.0
    k = np.floor(np.log10(magnitude)).astype(np.int64)
    big = magnitude.astype(np.longdouble)
    digits = np.rint(big * powers.take(416 - k))
    for wrong, shift in ((digits >= 1e17, 1), (digits < 1e16, -1)):
        index = np.flatnonzero(wrong)
        k[index] += shift
        digits[index] = np.rint(big[index] * powers.take(416 - k[index]))
    digits = digits.astype(np.uint64)
    digits[zero] = 0
    high = (digits // np.uint64(10**8)).astype(np.int64)
    low = (digits - high.astype(np.uint64) * np.uint64(10**8)).astype(np.int64)
    lead, high = np.divmod(high, 10**8)
    groups = (high // 10**4, high % 10**4, low // 10**4, low % 10**4)
    last = np.full(len(values), -1)
    for i, group in enumerate(groups):
        last[group != 0] = i
    words = np.empty((7, len(values)), dtype="<u4")
    words[0] = (np.signbit(values) * ord("-") | (lead + ord("0")) << 8
                | (last >= 0) * (ord(".") << 16))
    for i, group in enumerate(groups):
        words[1 + i] = np.where(last > i, full.take(group), stripped.take(group))
    words[5] = np.where(zero, 0, exponent_head.take(k + 400))
    words[6] = np.where(zero, 0, exponent_tail.take(k + 400)) | separators.astype("<u4") << 8
    return np.ascontiguousarray(words.T).tobytes().replace(b"\0", b"")


def format_csv(table, every=1):
    """The CSV text of ``table`` ``{name: samples}`` (finite floats): a header line, then
    every ``every``-th row, each float as a decimal that reads back as the same float."""
    data = np.column_stack([np.asarray(values, dtype=float) for values in table.values()])
    data = data[::every]
    header = (",".join(table) + "\n").encode()
    if not _EXTENDED:
        return header + "".join(",".join(map(repr, row)) + "\n" for row in data.tolist()).encode()
    separators = np.full((CHUNK, data.shape[1]), ord(","), dtype=np.uint8)
    separators[:, -1] = ord("\n")
    return header + b"".join(
        _cells(data[first:first + CHUNK].ravel(), separators[:len(data) - first].ravel())
        for first in range(0, len(data), CHUNK))

