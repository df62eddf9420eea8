"""The torque-map CSV reader's scanner in C, for large files (see ``_torque_map``).

One pass over a file's data lines finds each cell, strips it of spaces and tabs, runs each
numeric cell through the number automaton of ``_NUMBER`` (its tables are passed in, so
there is one grammar) and converts it exactly where Clinger's fast path applies (at most 15
significant digits, a power of ten up to 22: one correctly rounded operation, so float() of
the text bit for bit); the other valid numbers are left to strtod, afterwards, as in the
numpy path. Text cells get an id: one shared id per distinct cell of up to 3 bytes, else
their own. It vouches only for files it accepts whole: at anything else (an error of any
kind, quoting it does not handle) it stops, and the numpy path or the csv module parses the
file and reports what is wrong.

It is compiled once per machine by the C compiler recopt uses for the C export, into the
same cache, trusted on the same terms (:mod:`recopt._cache`: the user's own, else a private
temporary folder, with a warning); its name carries a hash of the source, the flags and
the compiler. It is C, not numba, because every process would pay numba's import and first
compilation before its first file, a large share of the time a large file may take, where
loading a cached library costs next to nothing.
Without a compiler, or if the build fails, the numpy path reads every file.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
from collections.abc import Callable
from typing import Any

__all__ = ["REFER", "scanner"]

#: The scanner's status: accepted (0), or handed back to the reference parsers (1), or out
#: of memory (2, handed back too).
REFER = 1
PREFIX = "recopt_csv"
HEADER = """#include <stdint.h>
int64_t recopt_csv_scan(const uint8_t *u, int64_t n, int64_t pos, int64_t line0,
                        const int64_t *kinds, int64_t ncols, int64_t ntext, int64_t maxrows,
                        int64_t quoted, const uint8_t *cls, const int8_t *dfa,
                        const uint8_t *accept, const uint8_t *mantissa,
                        const uint8_t *fraction, const double *pow10, int64_t max_chars,
                        double *nums, int32_t *lines, int32_t *ids, uint8_t *texts,
                        uint8_t *pool, int64_t *slow, int64_t slow_cap, int64_t cap,
                        int64_t *counts);
"""
SOURCE = r"""#include <stdint.h>
#include <stdlib.h>
#include "recopt_csv.h"

#define REFER 1
#define NOMEM 2

static uint64_t slot(int64_t key, int bits) {
    return ((uint64_t)key * UINT64_C(0x9E3779B97F4A7C15)) >> (64 - bits);
}

int64_t recopt_csv_scan(const uint8_t *u, int64_t n, int64_t pos, int64_t line0,
                        const int64_t *kinds, int64_t ncols, int64_t ntext, int64_t maxrows,
                        int64_t quoted, const uint8_t *cls, const int8_t *dfa,
                        const uint8_t *accept, const uint8_t *mantissa,
                        const uint8_t *fraction, const double *pow10, int64_t max_chars,
                        double *nums, int32_t *lines, int32_t *ids, uint8_t *texts,
                        uint8_t *pool, int64_t *slow, int64_t slow_cap, int64_t cap,
                        int64_t *counts) {
    int64_t row = 0, line = line0, i = pos, tlen = 0, nlong = 0, plen = 0, npool = 0;
    int64_t nslow = 0, status = 0;
    int bits = 12;
    int64_t *hkeys = malloc(sizeof(int64_t) << bits);
    int32_t *hvals = malloc(sizeof(int32_t) << bits);
    uint8_t *scratch = malloc((size_t)(4 * max_chars + 8));
    int64_t k;
    if (!hkeys || !hvals || !scratch) { status = NOMEM; goto done; }
    for (k = 0; k < ((int64_t)1 << bits); ++k) hkeys[k] = -1;
    while (i < n) {
        int64_t col = 0, j = i;
        uint8_t c = u[i];
        ++line;
        if (c == 10 || c == 13) {  /* an empty line: no row */
            i += (c == 13 && i + 1 < n && u[i + 1] == 10) ? 2 : 1;
            continue;
        }
        if (row >= maxrows) { status = REFER; goto done; }
        for (;;) {  /* one cell per pass, i at its first byte */
            const uint8_t *src = u;
            int64_t a, b, kind;
            if (quoted && i < n && u[i] == 34) {
                int escaped = 0;
                j = i + 1;
                for (;;) {
                    if (j >= n || u[j] == 10 || u[j] == 13) { status = REFER; goto done; }
                    if (u[j] == 34) {
                        if (j + 1 < n && u[j + 1] == 34) { escaped = 1; j += 2; continue; }
                        break;
                    }
                    ++j;
                }
                a = i + 1;
                b = j;
                ++j;  /* past the closing quote: a comma or the line's end must follow */
                if (j < n && u[j] != 44 && u[j] != 10 && u[j] != 13) {
                    status = REFER; goto done;
                }
                if (escaped) {
                    int64_t m = 0, q = a;
                    if (b - a > 4 * max_chars + 8) { status = REFER; goto done; }
                    while (q < b) { scratch[m++] = u[q]; q += (u[q] == 34) ? 2 : 1; }
                    src = scratch;
                    a = 0;
                    b = m;
                }
            } else {
                j = i;
                while (j < n && u[j] != 44 && u[j] != 10 && u[j] != 13) ++j;
                a = i;
                b = j;
            }
            if (col >= ncols) { status = REFER; goto done; }
            if (b - a > max_chars) {  /* characters: bytes that do not continue one */
                int64_t chars = 0;
                for (k = a; k < b; ++k) chars += (src[k] & 0xC0) != 0x80;
                if (chars > max_chars) { status = REFER; goto done; }
            }
            while (a < b && (src[a] == 32 || src[a] == 9)) ++a;
            while (b > a && (src[b - 1] == 32 || src[b - 1] == 9)) --b;
            kind = kinds[col];
            if (kind >= 0) {
                int state = 0, eneg = 0;
                int64_t mant = 0, digits = 0, frac = 0, expo = 0, e10;
                for (k = a; k < b; ++k) {
                    uint8_t byte = src[k], cl = cls[byte];
                    state = dfa[state * 6 + cl];
                    if (cl == 0) {
                        if (mantissa[state]) {
                            if (digits < 18) mant = mant * 10 + (byte - 48);
                            if (mant > 0) ++digits;
                            if (fraction[state]) ++frac;
                        } else if (state == 9) {
                            expo = expo * 10 + (byte - 48);
                            if (expo > 1000000) expo = 1000000;
                        }
                    } else if (cl == 1 && state == 8 && byte == 45) {
                        eneg = 1;
                    } else if (state == 10) {
                        break;
                    }
                }
                if (!accept[state]) { status = REFER; goto done; }
                e10 = (eneg ? -expo : expo) - frac;
                if (digits <= 15 && e10 >= -22 && e10 <= 22) {
                    double mf = (double)mant;
                    double v = e10 >= 0 ? mf * pow10[e10] : mf / pow10[-e10];
                    nums[kind * maxrows + row] = src[a] == 45 ? -v : v;
                } else {  /* many digits or a large exponent: strtod's, afterwards */
                    if (nslow == slow_cap) { status = REFER; goto done; }
                    slow[3 * nslow] = a;
                    slow[3 * nslow + 1] = b;
                    slow[3 * nslow + 2] = kind * maxrows + row;
                    ++nslow;
                }
            } else {
                int64_t t = -kind - 1, length = b - a;
                if (tlen + length + 1 > cap || plen + 4 > cap) { status = REFER; goto done; }
                if (length <= 3) {
                    int64_t key = length << 24;
                    uint64_t h;
                    for (k = a; k < b; ++k) key |= (int64_t)src[k] << (8 * (2 - (k - a)));
                    h = slot(key, bits);
                    while (hkeys[h] != -1 && hkeys[h] != key)
                        h = (h + 1) & (((uint64_t)1 << bits) - 1);
                    if (hkeys[h] == key) {
                        ids[row * ntext + t] = hvals[h];
                    } else {
                        for (k = a; k < b; ++k) pool[plen++] = src[k];
                        pool[plen++] = 10;
                        hkeys[h] = key;
                        hvals[h] = (int32_t)npool;
                        ids[row * ntext + t] = (int32_t)npool;
                        ++npool;
                        if (2 * npool > ((int64_t)1 << bits)) {  /* at most half full */
                            int64_t *nk;
                            int32_t *nv;
                            int64_t q, size = (int64_t)1 << (bits + 1);
                            nk = malloc(sizeof(int64_t) * (size_t)size);
                            nv = malloc(sizeof(int32_t) * (size_t)size);
                            if (!nk || !nv) { free(nk); free(nv); status = NOMEM; goto done; }
                            for (q = 0; q < size; ++q) nk[q] = -1;
                            for (q = 0; q < ((int64_t)1 << bits); ++q) {
                                uint64_t g;
                                if (hkeys[q] == -1) continue;
                                g = slot(hkeys[q], bits + 1);
                                while (nk[g] != -1) g = (g + 1) & (uint64_t)(size - 1);
                                nk[g] = hkeys[q];
                                nv[g] = hvals[q];
                            }
                            free(hkeys);
                            free(hvals);
                            hkeys = nk;
                            hvals = nv;
                            ++bits;
                        }
                    }
                } else {
                    for (k = a; k < b; ++k) texts[tlen++] = src[k];
                    texts[tlen++] = 10;
                    ++nlong;
                    ids[row * ntext + t] = (int32_t)-nlong;
                }
            }
            if (j < n && u[j] == 44) { i = j + 1; ++col; continue; }
            break;
        }
        if (col != ncols - 1) { status = REFER; goto done; }
        lines[row++] = (int32_t)line;
        i = j;
        if (i < n) i += (u[i] == 13 && i + 1 < n && u[i + 1] == 10) ? 2 : 1;
    }
done:
    free(hkeys);
    free(hvals);
    free(scratch);
    counts[0] = row;
    counts[1] = tlen;
    counts[2] = plen;
    counts[3] = nslow;
    counts[4] = npool;
    return status;
}
"""
FLAGS = ("-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-O2", "-ffp-contract=off",
         "-fPIC", "-shared")


def _recipe() -> tuple[str, str, str] | None:
    """(compiler, driver source, library file name), or None without a compiler."""
    from ..codegen._compiler import compiler_identity, find_c_compiler

    cc = find_c_compiler()
    if cc is None:
        return None
    driver = f'#include "{PREFIX}.h"\n'
    key = hashlib.sha256("\0".join((HEADER, SOURCE, driver, *FLAGS, compiler_identity(cc))
                                   ).encode()).hexdigest()[:32]
    return cc, driver, f"{PREFIX}_{key}.so"


def library_name() -> str:
    """The file name of the scanner's library in the cache (a hash of the source, the
    flags and the compiler), or "" without a compiler."""
    recipe = _recipe()
    return "" if recipe is None else recipe[2]


@functools.cache
def scanner() -> Callable[..., int] | None:
    """``recopt_csv_scan`` from the cached library (built on first use), or None without a
    C compiler or a library that builds and loads."""
    from .. import _cache
    from ..codegen._compiler import build_library, cached_library
    from ..errors import ConfigurationError

    recipe = _recipe()
    if recipe is None:
        return None
    cc, driver, name = recipe
    try:
        root, path, found = cached_library(name)
        if not found:
            build_library(cc, FLAGS, HEADER, SOURCE, driver, PREFIX, root, path)
            if not _cache.is_private(root):
                _cache.evict(root, keep=path)
        lib = ctypes.CDLL(str(path))
    except (OSError, ConfigurationError):
        return None
    fn: Any = lib.recopt_csv_scan
    i64, p = ctypes.c_int64, ctypes.c_void_p
    fn.argtypes = [p, i64, i64, i64, p, i64, i64, i64, i64, p, p, p, p, p, p, i64,
                   p, p, p, p, p, p, i64, i64, p]
    fn.restype = i64
    return fn
