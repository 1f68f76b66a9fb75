/* _fastobj.h: what the units of wfbridge._fastobj share (private; see _fastobj.c).
 *
 * The includes and platform switches, the buffers, the scanner's output and
 * context, the number parser and the functions one unit defines for the others
 * (named wf_*, hidden from other shared objects). The number parser, buf_grow,
 * is_ws and is_digit stay static inline here: the scanner's and the tokeniser's
 * inner loops inline them, as they did when the extension was one file; so does
 * tuple_steal, which GCC specialises per unit for the constant sizes of its calls.
 */
#ifndef WF_FASTOBJ_H
#define WF_FASTOBJ_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include "pythread.h"
#include "structmember.h"

#include <float.h>
#include <math.h>
#include <limits.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#if defined(__GLIBC__) || defined(__APPLE__) || defined(__FreeBSD__) || \
    defined(__NetBSD__) || defined(__OpenBSD__) || defined(__DragonFly__)
#  include <locale.h>
#  if defined(__APPLE__) || defined(__FreeBSD__) || defined(__DragonFly__)
#    include <xlocale.h>
#  endif
#  define WF_STRTOD_L 1
typedef locale_t wf_locale;
#  define WF_NEWLOCALE() newlocale(LC_ALL_MASK, "C", (locale_t)0)
#  define WF_STRTOD(s, e, loc) strtod_l((s), (e), (loc))
#elif defined(_MSC_VER)
#  include <locale.h>
#  define WF_STRTOD_L 1
typedef _locale_t wf_locale;
#  define WF_NEWLOCALE() _create_locale(LC_NUMERIC, "C")
#  define WF_STRTOD(s, e, loc) _strtod_l((s), (e), (loc))
#endif

#if defined(__linux__)
#  include <sys/mman.h>
#endif

/* The exact fast paths need IEEE double arithmetic without excess precision. */
#if defined(FLT_EVAL_METHOD) && FLT_EVAL_METHOD == 0 && FLT_RADIX == 2 && DBL_MANT_DIG == 53
#  define WF_EXACT_FP 1
#else
#  define WF_EXACT_FP 0
#endif

/* the shared functions and variables below are not exported from the module */
#if defined(__GNUC__) && !defined(_WIN32) && !defined(__CYGWIN__)
#  pragma GCC visibility push(hidden)
#  define WF_VISIBILITY_PUSHED 1
#endif

/* the "C" locale of strtod_l, made at import (_fastobj.c) */
#ifdef WF_STRTOD_L
extern wf_locale wf_c_locale;
extern int wf_have_c_locale;
#endif

static const double P10[23] = {
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11,
    1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
};

#define TWO53 9007199254740992ULL

/* The extended step of parse_float: a long double with a 64-bit significand (x87 on
 * x86-64 and i386 Linux/BSD/macOS) holds every 19-digit significand and 10^k up to
 * k = 27 exactly, so one extended multiplication or division rounds once; checked at
 * import (wf_ext_ok: the x87 precision control may have been lowered). */
#if WF_EXACT_FP && LDBL_MANT_DIG == 64 && (defined(__x86_64__) || defined(__i386__))
#  define WF_EXT_FP 1
static const long double P10L[28] = {
    1e0L, 1e1L, 1e2L, 1e3L, 1e4L, 1e5L, 1e6L, 1e7L, 1e8L, 1e9L, 1e10L, 1e11L, 1e12L,
    1e13L, 1e14L, 1e15L, 1e16L, 1e17L, 1e18L, 1e19L, 1e20L, 1e21L, 1e22L, 1e23L, 1e24L,
    1e25L, 1e26L, 1e27L,
};
extern int wf_ext_ok;

/* whether long double operations round to 64 bits (set once, at import;
 * _fastobj_common.c) */
void wf_ext_check(void);
#else
#  define WF_EXT_FP 0
#endif

/* ------------------------------------------------------------------ buffers */

/* Big buffers are mapped directly on Linux: they grow with mremap (no copy,
 * where realloc copies everything below glibc's mmap threshold, up to 32 MiB)
 * and are populated ahead in 2 MiB steps (one madvise instead of 512 page
 * faults, which are dear on virtual machines). `lim` is where the next check
 * is due: min(cap, populated). */
#if defined(__linux__) && defined(MREMAP_MAYMOVE)
#  define WF_MAP 1
#  ifndef MADV_POPULATE_WRITE
#    define MADV_POPULATE_WRITE 23
#  endif
#endif

typedef struct {
    char *p;
    size_t n, cap, lim;
    int mapped;
} Buf;

/* _fastobj_common.c */
int wf_buf_grow_slow(Buf *b, size_t want);
void wf_mem_free(char *p, size_t cap, int mapped);
void wf_buf_free(Buf *b);

static inline int
buf_grow(Buf *b, size_t need)
{
    size_t want = b->n + need;
    if (want <= b->lim)
        return 0;
    return wf_buf_grow_slow(b, want);
}

#define BUF_AT(b, type) ((type *)((b).p + (b).n))

/* ------------------------------------------------------------------ output */

enum { K_V = 0, K_VT, K_VN, K_VP, K_F, K_L, K_P, K_DEFER, K_NONE };
static const int VWIDTH[4] = {4, 3, 3, 3};

typedef struct {
    Buf vrow[4], varity[4], vcolor;
    Buf corners[3], offsets[3], state[3], pline[3];
    Buf events;
    int64_t nv[4];   /* rows per vertex kind */
    int64_t np[3];   /* elements per polygon kind */
    int64_t nc[3];   /* corners per polygon kind */
    /* relative mode: the second half of a split parse does not know the counts
     * before it; see resolve() and merge() */
    int relative;
    int has_neg;
    int64_t max_excess[3], min_rel[3];
    /* the event being built */
    int ev_type;
    int64_t ev_first, ev_count, ev_line, ev_col;
    int oom;
} Out;

/* _fastobj_scan.c */
int wf_out_init(Out *o, int relative);
void wf_out_free(Out *o);

/* ------------------------------------------------------------------ numbers */

/*
 * Numbers: the token syntax is the general reader's regex
 *     [+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?
 * (ASCII digits only; anything else goes to the general reader). The value is
 * exactly Python's float(): when the decimal significand M has at most 19
 * digits, M <= 2^53 and the power of ten 10^|e| <= 10^22, both are exact
 * doubles and one IEEE multiplication or division gives the correctly rounded
 * result (Clinger's fast path, the same one CPython's dtoa.c takes); every
 * other token goes to strtod_l() in the "C" locale, which glibc and the BSDs
 * round correctly. Without strtod_l such lines go to the general reader.
 */
static inline int
is_ws(unsigned char c)
{
    return c == ' ' || c == '\t' || c == '\f' || c == '\v';
}

static inline int
is_digit(unsigned char c)
{
    return (unsigned)(c - '0') < 10u;
}

/* Parse one float token at *pp (the general reader's number syntax, ending at
 * whitespace or `end`). Returns 1 and advances *pp, or 0 (not handled here). */
static inline int
parse_float(const unsigned char **pp, const unsigned char *end, double *out)
{
    const unsigned char *p = *pp, *start = p, *ds;
    int neg = 0, many, nint, nfrac = 0;
    uint64_t m = 0;
    long exp10 = 0;
    double v;

    if (p < end && (*p == '+' || *p == '-')) {
        neg = *p == '-';
        p++;
    }
    /* all digits go into m; with more than 19 of them m may have wrapped and
     * only strtod can say (leading zeros count too: rare) */
    ds = p;
    while (p < end && is_digit(*p)) {
        m = m * 10 + (uint64_t)(*p - '0');
        p++;
    }
    nint = (int)(p - ds);
    if (p < end && *p == '.') {
        const unsigned char *fs = ++p;
        while (p < end && is_digit(*p)) {
            m = m * 10 + (uint64_t)(*p - '0');
            p++;
        }
        nfrac = (int)(p - fs);
    }
    many = nint + nfrac > 19;
    exp10 = -nfrac;
    if (nint == 0 && nfrac == 0)
        return 0;
    if (p < end && (*p == 'e' || *p == 'E')) {
        const unsigned char *es;
        int eneg = 0;
        long e = 0;
        p++;
        if (p < end && (*p == '+' || *p == '-')) {
            eneg = *p == '-';
            p++;
        }
        es = p;
        while (p < end && is_digit(*p)) {
            if (e < 100000000L)
                e = e * 10 + (*p - '0');
            p++;
        }
        if (p == es)
            return 0;
        exp10 += eneg ? -e : e;
    }
    if (p < end && !is_ws(*p))
        return 0;
    if (m == 0 && !many) {
        v = 0.0;
        goto done;
    }
#if WF_EXACT_FP
    if (!many && m <= TWO53) {
        if (exp10 >= 0 && exp10 <= 22) {
            v = (double)m * P10[exp10];
            goto done;
        }
        if (exp10 < 0 && exp10 >= -22) {
            v = (double)m / P10[-exp10];
            goto done;
        }
        if (exp10 > 22 && exp10 <= 22 + 15) {
            /* m * 10^(e-22) still an exact integer below 2^53? */
            uint64_t lim = TWO53;
            long k;
            for (k = 0; k < exp10 - 22; k++)
                lim /= 10;
            if (m <= lim) {
                v = (double)(m * (uint64_t)P10[exp10 - 22]) * 1e22;
                goto done;
            }
        }
    }
#endif
#if WF_EXT_FP
    /* m exact, 10^|exp10| exact: q is m * 10^exp10 rounded once to 64 bits; rounding q
     * to double gives m * 10^exp10 correctly rounded unless q is exactly halfway between
     * two doubles. (The halfway points of doubles need 54 bits: q is the nearest 64-bit
     * value to the exact one, so no halfway point lies strictly between them; if the
     * exact value were on the other side of the one nearest to q, that point would be
     * nearer to it than q.) |q| is within 1e-27..1e46: no subnormal, no overflow. */
    if (!many && wf_ext_ok && exp10 >= -27 && exp10 <= 27) {
        long double q = exp10 >= 0 ? (long double)m * P10L[exp10]
                                   : (long double)m / P10L[-exp10];
        double d = (double)q;
        if ((long double)d != q) {
            double d2 = nextafter(d, q > (long double)d ? INFINITY : -INFINITY);
            if (((long double)d + (long double)d2) * 0.5L == q)
                goto exact;  /* halfway: ties to even, strtod says which */
        }
        v = d;
        goto done;
    }
exact:
#endif
#ifdef WF_STRTOD_L
    if (!wf_have_c_locale)
        return 0;
    {
        char *e;
        v = WF_STRTOD((const char *)start, &e, wf_c_locale);
        /* out of the float64 range: the general reader says so */
        if ((const unsigned char *)e != p || isinf(v))
            return 0;
        *pp = p;
        *out = v;     /* strtod applied the sign */
        return 1;
    }
#else
    return 0;
#endif
done:
    *out = neg ? -v : v;
    *pp = p;
    return 1;
}

/* ------------------------------------------------------------------ keywords */

#define MAX_KW 64
typedef struct {
    int n;
    char *name[MAX_KW];
    size_t len[MAX_KW];
} KwTable;

/* ------------------------------------------------------------------ scanning */

typedef struct {
    long long splits;       /* runs split over two threads */
    long long merged;       /* second halves merged */
    long long adopted;      /* buffers taken over from a second half without a copy */
    long long reread;       /* second halves read again in order */
    long long aborted;      /* second halves abandoned (the first half stopped) */
} Stats;

typedef struct {
    const unsigned char *text;
    Py_ssize_t len;
    const KwTable *stop;        /* keywords the general reader must read */
    volatile int *abort_flag;   /* set by the first half when it stops early */
    Py_ssize_t seq_bytes, par_bytes;
    Stats *stats;
} ScanCtx;

enum { SCAN_END = 0, SCAN_STOP = 1, SCAN_OOM = -1, SCAN_ABORT = 2 };

/* scan from pos, splitting long runs over two threads (_fastobj_scan.c) */
int wf_scan_all(Out *o, const ScanCtx *base, int threads, Py_ssize_t pos, int64_t *line,
                Py_ssize_t *stop);

/* ------------------------------------------------------------------ threads */

typedef struct {
    void (*fn)(void *);
    void *arg;
    PyThread_type_lock done;
    int started;
} Job;

/* start fn(arg) on a new thread; returns 0 if it could not (run it yourself) */
int wf_job_start(Job *j, void (*fn)(void *), void *arg);
void wf_job_join(Job *j);  /* (_fastobj_common.c) */

/* ------------------------------------------------------------------ Python objects */

/* The UCS-1 bytes of a str of kind 1, of a bytes object, or of any other object with
 * a simple buffer (an ASCII file's memory map, read without decoding it). A TextView
 * holds such a buffer until wf_text_release; str and bytes need no release. */
typedef struct {
    const unsigned char *data;
    Py_ssize_t len;
    Py_buffer buf;
    int held;
} TextView;

int wf_text_get(PyObject *obj, TextView *tv);
void wf_text_release(TextView *tv);

/* A tuple of n new references, taken (released on failure; NULL ones mean an error is
 * set): what Py_BuildValue("(N...)") makes, without parsing a format per call.
 * Static (inline only keeps the copies quiet where it is unused): GCC specialises
 * each unit's copy for the constant n of its calls, as it did in one file. */
static inline PyObject *
tuple_steal(int n, ...)
{
    va_list ap;
    PyObject *t = PyTuple_New(n);
    int i, bad = t == NULL;
    va_start(ap, n);
    for (i = 0; i < n; i++) {
        PyObject *o = va_arg(ap, PyObject *);
        if (o == NULL)
            bad = 1;
        else if (bad)
            Py_DECREF(o);
        else
            PyTuple_SET_ITEM(t, i, o);
    }
    va_end(ap);
    if (bad) {
        Py_XDECREF(t);
        return NULL;
    }
    return t;
}

#define LL(x) PyLong_FromLongLong((long long)(x))

int wf_get_buffer(PyObject *obj, Py_buffer *view, size_t itemsize);

/* _fastobj_scanner.c */
extern PyTypeObject wf_BlockType, wf_ScannerType;

/* ------------------------------------------------------------------ module functions */

/* the docstring of a module function, for the method table in _fastobj.c */
#define WF_DOCVAR(name, str) const char name[] = PyDoc_STR(str)

/* _fastobj_common.c */
extern const char wf_is_ascii_doc[], wf_ucs1_doc[];
PyObject *wf_is_ascii(PyObject *mod, PyObject *obj);
PyObject *wf_ucs1(PyObject *mod, PyObject *text);
PyObject *wf_py_parse_float(PyObject *mod, PyObject *arg);

/* _fastobj_format.c */
extern const char wf_format_vertices_doc[], wf_format_polygons_doc[];
PyObject *wf_format_vertices(PyObject *mod, PyObject *args);
PyObject *wf_format_polygons(PyObject *mod, PyObject *args);
PyObject *wf_py_repr_float(PyObject *mod, PyObject *arg);
PyObject *wf_py_fast_repr(PyObject *mod, PyObject *arg);

/* _fastobj_freeform.c */
extern const char wf_freeform_lines_doc[], wf_register_classes_doc[], wf_make_location_doc[];
PyObject *wf_freeform_lines(PyObject *mod, PyObject *args);
PyObject *wf_register_classes(PyObject *mod, PyObject *args);
PyObject *wf_make_location(PyObject *mod, PyObject *const *args, Py_ssize_t nargs);

/* _fastobj_crossings.c */
extern const char wf_first_crossings_doc[];
PyObject *wf_first_crossings(PyObject *mod, PyObject *args);

#ifdef WF_VISIBILITY_PUSHED
#  pragma GCC visibility pop
#endif

#endif /* WF_FASTOBJ_H */
