/* _fastobj.c: the native fast path of wfbridge's polygon reader and writer.
 *
 * Python C API only (no numpy C API): buffers are plain malloc'd memory that
 * `Scanner.take()` hands to Python as writable buffer objects, which
 * wfbridge.fastpath wraps with np.frombuffer (no copy).
 *
 * Reading (class Scanner). `scan()` parses runs of v/vt/vn/vp/f/l/p lines
 * straight into the vertex and polygon buffers and stops at the first line it
 * does not handle exactly as the general reader would (anything that would
 * produce a diagnostic, a comment after a statement, a continuation, a
 * free-form statement, call, csh ...). Single-line statements that only set
 * state (g, usemtl, s, ...), unknown statements and comment lines are passed
 * back as "deferred" regions, which the general reader then reads in order.
 * Long runs are split in two halves parsed by two threads; the second half
 * resolves references relative to its start and is checked and rebased when
 * it is merged (or re-parsed sequentially if it cannot be).
 * `freeform_lines()` tokenises the plain free-form body lines (parm, trim/hole/scrv,
 * end, curv2, surf) that the reader's quick lane reads (wfbridge/reader/quick.py,
 * whose pure-Python code reads the same lines to the same items without it).
 *
 * Numbers: the token syntax is the general reader's regex
 *     [+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?
 * (ASCII digits only; anything else goes to the general reader). The value is
 * exactly Python's float(): when the decimal significand M has at most 19
 * digits, M <= 2^53 and the power of ten 10^|e| <= 10^22, both are exact
 * doubles and one IEEE multiplication or division gives the correctly rounded
 * result (Clinger's fast path, the same one CPython's dtoa.c takes); every
 * other token goes to strtod_l() in the "C" locale, which glibc and the BSDs
 * round correctly. Without strtod_l such lines go to the general reader.
 *
 * Writing (format_vertices, format_polygons). Floats are written as Python's
 * repr() without a trailing ".0" (PyOS_double_to_string(x, 'r', 0, 0)). A
 * fast path finds the decimal m * 10^-s with m <= 10^15 nearest to x and
 * accepts it only when (double)m / 10^s == x, an exact round-trip check; on
 * the 15-significant-digit grid at most one point can round-trip (the grid
 * spacing exceeds the width of x's rounding interval), so that point, with
 * trailing zeros stripped, is the shortest round-trip string, i.e. what repr
 * gives. Everything else (16-17 digits, tiny or huge values, inf, nan) uses
 * PyOS_double_to_string itself, with the GIL held.
 */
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

#ifdef WF_STRTOD_L
static wf_locale c_locale;
static int have_c_locale = 0;
#endif

static const double P10[23] = {
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11,
    1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
};

#define TWO53 9007199254740992ULL

/* The extended step of parse_float: a long double with a 64-bit significand (x87 on
 * x86-64 and i386 Linux/BSD/macOS) holds every 19-digit significand and 10^k up to
 * k = 27 exactly, so one extended multiplication or division rounds once; checked at
 * import (ext_ok: the x87 precision control may have been lowered). */
#if WF_EXACT_FP && LDBL_MANT_DIG == 64 && (defined(__x86_64__) || defined(__i386__))
#  define WF_EXT_FP 1
static const long double P10L[28] = {
    1e0L, 1e1L, 1e2L, 1e3L, 1e4L, 1e5L, 1e6L, 1e7L, 1e8L, 1e9L, 1e10L, 1e11L, 1e12L,
    1e13L, 1e14L, 1e15L, 1e16L, 1e17L, 1e18L, 1e19L, 1e20L, 1e21L, 1e22L, 1e23L, 1e24L,
    1e25L, 1e26L, 1e27L,
};
static int ext_ok = 0;

/* whether long double operations round to 64 bits (set once, at import) */
static void
ext_check(void)
{
    volatile long double one = 1.0L, tiny = 0x1p-63L, x;
    volatile long double a = 9007199254740993.0L, b = 3.0L, q;  /* (2^53 + 1) / 3 */
    x = one + tiny;
    q = a * b;
    ext_ok = x != one && q == 27021597764222979.0L && P10L[27] == 1e27L &&
             (uint64_t)(P10L[27] / 1e8L) == 10000000000000000000ULL;
}
#else
#  define WF_EXT_FP 0
#endif
#define BIAS ((int64_t)1 << 61)
#define NEG_MARK (-((int64_t)1 << 60))

/* defaults of Scanner(seq_bytes=, par_bytes=) */
#define SEQ_BYTES ((Py_ssize_t)1 << 20)   /* parse this much alone before splitting */
#define PAR_BYTES ((Py_ssize_t)4 << 20)   /* split only when this much remains */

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
#define MAP_BYTES ((size_t)1 << 20)
#define POP_BYTES ((size_t)2 << 20)

typedef struct {
    char *p;
    size_t n, cap, lim;
    int mapped;
} Buf;

#ifdef WF_MAP
static int populate_ok = 1;
#endif

static int
buf_grow_slow(Buf *b, size_t want)
{
    size_t cap = b->cap ? b->cap : 4096;
    char *p;
#ifdef WF_MAP
    if (want <= b->cap && b->mapped) {
        /* populate the next step (madvise wants a page-aligned start) */
        size_t lo = b->lim & ~(size_t)4095, hi = want + POP_BYTES;
        if (hi > b->cap)
            hi = b->cap;
        if (populate_ok && madvise(b->p + lo, hi - lo, MADV_POPULATE_WRITE) != 0)
            populate_ok = 0;    /* older kernels: fault page by page */
        b->lim = hi;
        return 0;
    }
#endif
    while (cap < want)
        cap *= 2;
#ifdef WF_MAP
    if (cap >= MAP_BYTES) {
        void *m;
        size_t populated = b->mapped ? b->lim : b->n;
        if (b->mapped) {
            m = mremap(b->p, b->cap, cap, MREMAP_MAYMOVE);
        }
        else {
            m = mmap(NULL, cap, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
            if (m != MAP_FAILED) {
                if (b->n)
                    memcpy(m, b->p, b->n);
                free(b->p);
            }
        }
        if (m == MAP_FAILED)
            return -1;
        b->p = (char *)m;
        b->lim = populated;
        b->cap = cap;
        b->mapped = 1;
        return buf_grow_slow(b, want);             /* populate */
    }
#endif
    p = (char *)realloc(b->p, cap);
    if (p == NULL)
        return -1;
    b->p = p;
    b->cap = b->lim = cap;
    return 0;
}

static inline int
buf_grow(Buf *b, size_t need)
{
    size_t want = b->n + need;
    if (want <= b->lim)
        return 0;
    return buf_grow_slow(b, want);
}

static void
mem_free(char *p, size_t cap, int mapped)
{
#ifdef WF_MAP
    if (mapped) {
        munmap(p, cap);
        return;
    }
#endif
    (void)cap;
    (void)mapped;
    free(p);
}

static void
buf_free(Buf *b)
{
    if (b->p)
        mem_free(b->p, b->cap, b->mapped);
    b->p = NULL;
    b->n = b->cap = b->lim = 0;
    b->mapped = 0;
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

static int
out_init(Out *o, int relative)
{
    int k;
    memset(o, 0, sizeof(*o));
    o->relative = relative;
    o->ev_type = K_NONE;
    for (k = 0; k < 3; k++) {
        if (buf_grow(&o->offsets[k], sizeof(int64_t)) < 0)
            return -1;
        *BUF_AT(o->offsets[k], int64_t) = 0;
        o->offsets[k].n += sizeof(int64_t);
        o->max_excess[k] = INT64_MIN;
        o->min_rel[k] = INT64_MAX;
    }
    return 0;
}

static void
out_free(Out *o)
{
    int k;
    for (k = 0; k < 4; k++) {
        buf_free(&o->vrow[k]);
        buf_free(&o->varity[k]);
    }
    buf_free(&o->vcolor);
    for (k = 0; k < 3; k++) {
        buf_free(&o->corners[k]);
        buf_free(&o->offsets[k]);
        buf_free(&o->state[k]);
        buf_free(&o->pline[k]);
    }
    buf_free(&o->events);
}

/* events: 5 int64 each: (type, first, count, line, col); for K_DEFER
 * (type, start offset, end offset, first line, 0) */
static void
ev_flush(Out *o)
{
    int64_t *e;
    if (o->ev_type == K_NONE)
        return;
    if (buf_grow(&o->events, 5 * sizeof(int64_t)) < 0) {
        o->oom = 1;
        return;
    }
    e = BUF_AT(o->events, int64_t);
    e[0] = o->ev_type;
    e[1] = o->ev_first;
    e[2] = o->ev_count;
    e[3] = o->ev_line;
    e[4] = o->ev_col;
    o->events.n += 5 * sizeof(int64_t);
    o->ev_type = K_NONE;
}

/* one more statement of kind `type`; `first` is its row or element index */
static inline void
ev_item(Out *o, int type, int64_t first, int64_t line, int64_t col)
{
    if (o->ev_type == type) {
        o->ev_count++;
        return;
    }
    ev_flush(o);
    o->ev_type = type;
    o->ev_first = first;
    o->ev_count = 1;
    o->ev_line = line;
    o->ev_col = col;
}

static inline void
ev_defer(Out *o, Py_ssize_t start, Py_ssize_t end, int64_t line)
{
    if (o->ev_type == K_DEFER) {
        o->ev_count = end;
        return;
    }
    ev_flush(o);
    o->ev_type = K_DEFER;
    o->ev_first = start;
    o->ev_count = end;
    o->ev_line = line;
    o->ev_col = 0;
}

/* ------------------------------------------------------------------ numbers */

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
    if (!many && ext_ok && exp10 >= -27 && exp10 <= 27) {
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
    if (!have_c_locale)
        return 0;
    {
        char *e;
        v = WF_STRTOD((const char *)start, &e, c_locale);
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

/* A reference: [+-]?\d+ (at most 18 significant digits). */
static inline int
parse_ref(const unsigned char **pp, const unsigned char *end, int64_t *out)
{
    const unsigned char *p = *pp, *ds, *sig;
    int neg = 0;
    int64_t v = 0;
    if (p < end && (*p == '+' || *p == '-')) {
        neg = *p == '-';
        p++;
    }
    ds = p;
    while (p < end && *p == '0')
        p++;
    sig = p;
    while (p < end && is_digit(*p)) {
        v = v * 10 + (*p - '0');
        p++;
        if (p - sig > 18)
            return 0;
    }
    if (p == ds)
        return 0;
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

static int
kw_find(const KwTable *t, const unsigned char *s, size_t n)
{
    int i;
    for (i = 0; i < t->n; i++)
        if (t->len[i] == n && memcmp(t->name[i], s, n) == 0)
            return 1;
    return 0;
}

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

/* resolve one reference part j (0 v, 1 vt, 2 vn); returns 0 if out of range */
static inline int
resolve(Out *o, int j, int64_t n, int64_t *idx, int64_t *fx, int64_t *fr, int *neg)
{
    int64_t cnt = o->nv[j];
    if (n == 0)
        return 0;
    if (!o->relative) {
        int64_t i = n > 0 ? n - 1 : cnt + n;
        if (i < 0 || i >= cnt)
            return 0;
        *idx = i;
        return 1;
    }
    if (n > 0) {
        int64_t ex = (n - 1) - cnt;
        if (ex > fx[j])
            fx[j] = ex;
        *idx = n - 1;
    }
    else {
        int64_t rel = cnt + n;
        if (rel < fr[j])
            fr[j] = rel;
        *idx = rel - BIAS;
        *neg = 1;
    }
    return 1;
}

static int
scan_vertex(Out *o, int kind, const unsigned char *q, const unsigned char *lec)
{
    double vals[7];
    int n = 0;
    double *row, *col;
    for (;;) {
        while (q < lec && is_ws(*q))
            q++;
        if (q == lec)
            break;
        if (n == 7 || !parse_float(&q, lec, &vals[n]))
            return 0;
        n++;
    }
    switch (kind) {
    case K_V:
        if (!(n == 3 || n == 4 || n == 6 || n == 7))
            return 0;
        if ((n == 4 || n == 7) && !(vals[3] > 0))
            return 0;   /* WEIGHT_NONPOSITIVE: the general reader warns */
        break;
    case K_VN:
        if (n != 3)
            return 0;
        break;
    case K_VP:
        if (n < 1 || n > 3)
            return 0;
        if (n == 3 && !(vals[2] > 0))
            return 0;
        break;
    default: /* vt */
        if (n < 1 || n > 3)
            return 0;
    }
    if (buf_grow(&o->vrow[kind], 4 * sizeof(double)) < 0 ||
        buf_grow(&o->varity[kind], 1) < 0 ||
        (kind == K_V && buf_grow(&o->vcolor, 3 * sizeof(double)) < 0)) {
        o->oom = 1;
        return 0;
    }
    row = BUF_AT(o->vrow[kind], double);
    if (kind == K_V) {
        col = BUF_AT(o->vcolor, double);
        row[0] = vals[0];
        row[1] = vals[1];
        row[2] = vals[2];
        row[3] = (n == 4 || n == 7) ? vals[3] : 1.0;
        if (n >= 6) {
            col[0] = vals[n - 3];
            col[1] = vals[n - 2];
            col[2] = vals[n - 1];
        }
        else {
            col[0] = col[1] = col[2] = Py_NAN;
        }
        o->vcolor.n += 3 * sizeof(double);
    }
    else if (kind == K_VN) {
        row[0] = vals[0];
        row[1] = vals[1];
        row[2] = vals[2];
    }
    else {
        row[0] = vals[0];
        row[1] = n > 1 ? vals[1] : 0.0;
        row[2] = n > 2 ? vals[2] : (kind == K_VP ? 1.0 : 0.0);
    }
    o->vrow[kind].n += VWIDTH[kind] * sizeof(double);
    *BUF_AT(o->varity[kind], unsigned char) = (unsigned char)n;
    o->varity[kind].n += 1;
    o->nv[kind]++;
    return 1;
}

static int
scan_polygon(Out *o, int kind, const unsigned char *q, const unsigned char *lec, int64_t line)
{
    int pk = kind - K_F;
    int maxparts = kind == K_F ? 3 : kind == K_L ? 2 : 1;
    int minimum = kind == K_F ? 3 : kind == K_L ? 2 : 1;
    int form0 = -1, neg = 0, j;
    int64_t m = 0, raw;
    int64_t fx[3], fr[3];
    Buf *cb = &o->corners[pk];
    int64_t *dst;

    /* a corner takes at least two characters: room for all of them at once */
    if (buf_grow(cb, ((size_t)(lec - q) / 2 + 1) * 3 * sizeof(int64_t)) < 0) {
        o->oom = 1;
        return 0;
    }
    dst = (int64_t *)(cb->p + cb->n);

    for (j = 0; j < 3; j++) {
        fx[j] = o->max_excess[j];
        fr[j] = o->min_rel[j];
    }
    for (;;) {
        int64_t a[3] = {-1, -1, -1};
        int form = 1;
        while (q < lec && is_ws(*q))
            q++;
        if (q == lec)
            break;
        if (!parse_ref(&q, lec, &raw) || !resolve(o, 0, raw, &a[0], fx, fr, &neg))
            goto slow;
        if (q < lec && *q == '/') {
            if (maxparts < 2)
                goto slow;
            q++;
            if (q < lec && *q == '/') {
                if (maxparts < 3)
                    goto slow;
                q++;
                if (!parse_ref(&q, lec, &raw) || !resolve(o, 2, raw, &a[2], fx, fr, &neg))
                    goto slow;
                form |= 4;
            }
            else {
                if (!parse_ref(&q, lec, &raw) || !resolve(o, 1, raw, &a[1], fx, fr, &neg))
                    goto slow;
                form |= 2;
                if (q < lec && *q == '/') {
                    if (maxparts < 3)
                        goto slow;
                    q++;
                    if (!parse_ref(&q, lec, &raw) || !resolve(o, 2, raw, &a[2], fx, fr, &neg))
                        goto slow;
                    form |= 4;
                }
            }
        }
        if (q < lec && !is_ws(*q))
            goto slow;
        if (form0 < 0)
            form0 = form;
        else if (form != form0)
            goto slow;   /* MIXED_FACE_FORMS */
        dst[0] = a[0];
        dst[1] = a[1];
        dst[2] = a[2];
        dst += 3;
        m++;
    }
    if (m < minimum)
        goto slow;
    if (buf_grow(&o->offsets[pk], sizeof(int64_t)) < 0 ||
        buf_grow(&o->state[pk], sizeof(int32_t)) < 0 ||
        buf_grow(&o->pline[pk], sizeof(int64_t)) < 0) {
        o->oom = 1;
        goto slow;
    }
    cb->n += (size_t)m * 3 * sizeof(int64_t);
    o->nc[pk] += m;
    *BUF_AT(o->offsets[pk], int64_t) = o->nc[pk];
    o->offsets[pk].n += sizeof(int64_t);
    *BUF_AT(o->state[pk], int32_t) = 0;
    o->state[pk].n += sizeof(int32_t);
    *BUF_AT(o->pline[pk], int64_t) = line;
    o->pline[pk].n += sizeof(int64_t);
    o->np[pk]++;
    for (j = 0; j < 3; j++) {
        o->max_excess[j] = fx[j];
        o->min_rel[j] = fr[j];
    }
    if (neg)
        o->has_neg = 1;
    return 1;
slow:
    return 0;       /* nothing committed: the corners written stay beyond cb->n */
}

/* Parse lines from pos (a line start) up to end (a line start or the text
 * end). Returns SCAN_END (reached end), SCAN_STOP (*stop = start of the first
 * line the general reader must read), SCAN_ABORT or SCAN_OOM. *line is the
 * line number of *stop (or of end). */
static int
scan_range(Out *o, const ScanCtx *c, Py_ssize_t pos, Py_ssize_t end, int64_t *line,
           Py_ssize_t *stop)
{
    const unsigned char *text = c->text;
    int64_t ln = *line;
    int rc = SCAN_END;

    while (pos < end) {
        const unsigned char *ls = text + pos, *le, *lec, *q, *kw, *nl;
        Py_ssize_t next;
        size_t klen;
        int kind = K_NONE, ok;

        if (c->abort_flag && *c->abort_flag) {
            rc = SCAN_ABORT;
            break;
        }
        nl = (const unsigned char *)memchr(ls, '\n', (size_t)(end - pos));
        le = nl ? nl : text + end;
        next = nl ? (Py_ssize_t)(nl - text) + 1 : end;
        lec = le;
        if (lec > ls && lec[-1] == '\r')
            lec--;
        q = ls;
        while (q < lec && is_ws(*q))
            q++;
        if (q == lec) {                 /* blank line */
            pos = next;
            ln++;
            continue;
        }
        if (*q == '#') {                /* comment line: the general reader keeps it */
            ev_defer(o, pos, next, ln);
            pos = next;
            ln++;
            continue;
        }
        kw = q;
        while (q < lec && !is_ws(*q))
            q++;
        klen = (size_t)(q - kw);
        if (klen == 1) {
            switch (kw[0]) {
            case 'v': kind = K_V; break;
            case 'f': kind = K_F; break;
            case 'l': kind = K_L; break;
            case 'p': kind = K_P; break;
            }
        }
        else if (klen == 2 && kw[0] == 'v') {
            switch (kw[1]) {
            case 't': kind = K_VT; break;
            case 'n': kind = K_VN; break;
            case 'p': kind = K_VP; break;
            }
        }
        if (kind == K_NONE) {
            const unsigned char *t = lec;
            if (kw_find(c->stop, kw, klen))
                goto stop;
            /* a carriage return inside the line may separate tokens (then the
             * keyword may be another one): only the general reader decides */
            if (memchr(ls, '\r', (size_t)(lec - ls)))
                goto stop;
            while (t > kw && is_ws(t[-1]))
                t--;
            if (t[-1] == '\\')
                goto stop;              /* may continue: the general reader joins it */
            ev_defer(o, pos, next, ln);
            pos = next;
            ln++;
            continue;
        }
        {
            int64_t first = kind < 4 ? o->nv[kind] : o->np[kind - 4];
            ok = kind < 4 ? scan_vertex(o, kind, q, lec) : scan_polygon(o, kind, q, lec, ln);
            if (o->oom) {
                rc = SCAN_OOM;
                break;
            }
            if (!ok)
                goto stop;
            ev_item(o, kind, first, ln, (int64_t)(kw - ls) + 1);
        }
        pos = next;
        ln++;
        continue;
stop:
        rc = SCAN_STOP;
        break;
    }
    ev_flush(o);
    if (o->oom)
        rc = SCAN_OOM;
    *line = ln;
    *stop = pos;
    return rc;
}

/* ------------------------------------------------------------------ merging */

static int
append_buf(Buf *dst, const Buf *src, size_t skip)
{
    size_t n = src->n - skip;
    if (buf_grow(dst, n) < 0)
        return -1;
    memcpy(dst->p + dst->n, src->p + skip, n);
    dst->n += n;
    return 0;
}

/* can the second half t be rebased onto o (its references in range)? */
static int
merge_valid(const Out *o, const Out *t)
{
    int j;
    for (j = 0; j < 3; j++) {
        if (t->max_excess[j] != INT64_MIN && t->max_excess[j] >= o->nv[j])
            return 0;
        if (t->min_rel[j] != INT64_MAX && t->min_rel[j] < -o->nv[j])
            return 0;
    }
    return 1;
}

static void
buf_swap(Buf *a, Buf *b)
{
    Buf t = *a;
    *a = *b;
    *b = t;
}

/* rebase the second half's references that counted back across the split */
static void
fix_negative(int64_t *d, size_t n, const int64_t *nv)
{
    size_t i;
    for (i = 0; i < n; i++)
        if (d[i] < NEG_MARK)
            d[i] += BIAS + nv[i % 3];
}

/* Append the second half t to o. A kind o has no rows of yet takes t's
 * buffers as they are (no copy): with the split at a run boundary (see
 * split_point) that is the usual case. */
static int
merge(Out *o, Out *t, int64_t line_base, Stats *st)
{
    int k;
    size_t i, n;
    for (k = 0; k < 4; k++) {
        if (t->nv[k] == 0)
            continue;
        if (o->nv[k] == 0) {
            st->adopted++;
            buf_swap(&o->vrow[k], &t->vrow[k]);
            buf_swap(&o->varity[k], &t->varity[k]);
            if (k == K_V)
                buf_swap(&o->vcolor, &t->vcolor);
            continue;
        }
        if (append_buf(&o->vrow[k], &t->vrow[k], 0) < 0 ||
            append_buf(&o->varity[k], &t->varity[k], 0) < 0 ||
            (k == K_V && append_buf(&o->vcolor, &t->vcolor, 0) < 0))
            return -1;
    }
    for (k = 0; k < 3; k++) {
        int64_t *d, cbase = o->nc[k];
        const int64_t *s;
        if (t->np[k] == 0)
            continue;
        if (o->np[k] == 0) {
            st->adopted++;
            /* o's offsets are [0] and its corner count 0: t's buffers need no
             * rebasing but for lines and references across the split */
            buf_swap(&o->corners[k], &t->corners[k]);
            buf_swap(&o->offsets[k], &t->offsets[k]);
            buf_swap(&o->state[k], &t->state[k]);
            buf_swap(&o->pline[k], &t->pline[k]);
            if (t->has_neg)
                fix_negative((int64_t *)o->corners[k].p, o->corners[k].n / sizeof(int64_t),
                             o->nv);
            d = (int64_t *)o->pline[k].p;
            n = o->pline[k].n / sizeof(int64_t);
            for (i = 0; i < n; i++)
                d[i] += line_base;
            continue;
        }
        n = t->corners[k].n / sizeof(int64_t);
        if (buf_grow(&o->corners[k], t->corners[k].n) < 0)
            return -1;
        d = BUF_AT(o->corners[k], int64_t);
        if (n)
            memcpy(d, t->corners[k].p, n * sizeof(int64_t));
        if (t->has_neg)
            fix_negative(d, n, o->nv);
        o->corners[k].n += n * sizeof(int64_t);
        /* offsets (skip the leading 0) */
        n = t->offsets[k].n / sizeof(int64_t) - 1;
        if (buf_grow(&o->offsets[k], n * sizeof(int64_t)) < 0)
            return -1;
        d = BUF_AT(o->offsets[k], int64_t);
        s = (const int64_t *)t->offsets[k].p + 1;
        for (i = 0; i < n; i++)
            d[i] = s[i] + cbase;
        o->offsets[k].n += n * sizeof(int64_t);
        if (append_buf(&o->state[k], &t->state[k], 0) < 0)
            return -1;
        n = t->pline[k].n / sizeof(int64_t);
        if (buf_grow(&o->pline[k], t->pline[k].n) < 0)
            return -1;
        d = BUF_AT(o->pline[k], int64_t);
        s = (const int64_t *)t->pline[k].p;
        for (i = 0; i < n; i++)
            d[i] = s[i] + line_base;
        o->pline[k].n += n * sizeof(int64_t);
    }
    /* events */
    n = t->events.n / sizeof(int64_t);
    if (buf_grow(&o->events, t->events.n) < 0)
        return -1;
    {
        int64_t *d = BUF_AT(o->events, int64_t);
        const int64_t *s = (const int64_t *)t->events.p;
        for (i = 0; i < n; i += 5) {
            int64_t type = s[i];
            d[i] = type;
            d[i + 1] = s[i + 1] + (type < 4 ? o->nv[type] : type < K_DEFER ? o->np[type - 4] : 0);
            d[i + 2] = s[i + 2];
            d[i + 3] = s[i + 3] + line_base;
            d[i + 4] = s[i + 4];
        }
        o->events.n += n * sizeof(int64_t);
    }
    for (k = 0; k < 4; k++)
        o->nv[k] += t->nv[k];
    for (k = 0; k < 3; k++) {
        o->np[k] += t->np[k];
        o->nc[k] += t->nc[k];
    }
    return 0;
}

/* ------------------------------------------------------------------ threads */

typedef struct {
    void (*fn)(void *);
    void *arg;
    PyThread_type_lock done;
    int started;
} Job;

static void
job_main(void *p)
{
    Job *j = (Job *)p;
    j->fn(j->arg);
    PyThread_release_lock(j->done);
}

/* start fn(arg) on a new thread; returns 0 if it could not (run it yourself) */
static int
job_start(Job *j, void (*fn)(void *), void *arg)
{
    j->fn = fn;
    j->arg = arg;
    j->started = 0;
    j->done = PyThread_allocate_lock();
    if (j->done == NULL)
        return 0;
    PyThread_acquire_lock(j->done, WAIT_LOCK);
    if (PyThread_start_new_thread(job_main, j) == PYTHREAD_INVALID_THREAD_ID) {
        PyThread_release_lock(j->done);
        PyThread_free_lock(j->done);
        j->done = NULL;
        return 0;
    }
    j->started = 1;
    return 1;
}

static void
job_join(Job *j)
{
    if (j->started) {
        PyThread_acquire_lock(j->done, WAIT_LOCK);
        PyThread_release_lock(j->done);
    }
    if (j->done)
        PyThread_free_lock(j->done);
    j->done = NULL;
    j->started = 0;
}

typedef struct {
    Out out;
    ScanCtx ctx;
    Py_ssize_t pos, end, stop;
    int64_t line;
    int rc;
} Half;

static void
half_run(void *p)
{
    Half *h = (Half *)p;
    h->rc = scan_range(&h->out, &h->ctx, h->pos, h->end, &h->line, &h->stop);
}

/* the next line start at or after pos (or len) */
static Py_ssize_t
line_start_after(const unsigned char *text, Py_ssize_t len, Py_ssize_t pos)
{
    const unsigned char *nl;
    if (pos >= len)
        return len;
    if (pos > 0 && text[pos - 1] == '\n')
        return pos;
    nl = (const unsigned char *)memchr(text + pos, '\n', (size_t)(len - pos));
    return nl ? (Py_ssize_t)(nl - text) + 1 : len;
}

/* the kind of the line starting at ls (K_V..K_P, or K_NONE for anything else) */
static int
line_kind(const unsigned char *ls, const unsigned char *end)
{
    const unsigned char *q = ls;
    while (q < end && is_ws(*q))
        q++;
    if (q + 1 >= end || !is_ws(q[1])) {
        if (q + 2 < end && q[0] == 'v' && is_ws(q[2]))
            return q[1] == 't' ? K_VT : q[1] == 'n' ? K_VN : q[1] == 'p' ? K_VP : K_NONE;
        return K_NONE;
    }
    switch (q[0]) {
    case 'v': return K_V;
    case 'f': return K_F;
    case 'l': return K_L;
    case 'p': return K_P;
    }
    return K_NONE;
}

/* lo and hi are line starts, lo < hi, of different kinds: the first line
 * after lo whose kind differs from the line before it */
static Py_ssize_t
run_boundary(const unsigned char *text, Py_ssize_t len, Py_ssize_t lo, Py_ssize_t hi)
{
    int klo = line_kind(text + lo, text + len);
    for (;;) {
        Py_ssize_t m = line_start_after(text, len, lo + (hi - lo) / 2);
        if (m >= hi)
            m = line_start_after(text, len, lo + 1);
        if (m >= hi)
            return hi;
        if (line_kind(text + m, text + len) == klo)
            lo = m;
        else
            hi = m;
    }
}

/* Where the second thread starts: the middle of [b, len), moved to the
 * nearest boundary between runs of two kinds (vertices | faces) within a fifth
 * of the region, so that each half fills buffers of its own (see merge). */
static Py_ssize_t
split_point(const unsigned char *text, Py_ssize_t len, Py_ssize_t b)
{
    Py_ssize_t mid = line_start_after(text, len, b + (len - b) / 2);
    Py_ssize_t reach = (len - b) / 5, step = reach / 16, d;
    int kmid;
    if (mid >= len || step < 4096)
        return mid;
    kmid = line_kind(text + mid, text + len);
    for (d = step; d <= reach; d += step) {
        Py_ssize_t fwd = line_start_after(text, len, mid + d);
        Py_ssize_t back = line_start_after(text, len, mid - d);
        if (fwd < len && line_kind(text + fwd, text + len) != kmid)
            return run_boundary(text, len, line_start_after(text, len, mid + d - step), fwd);
        if (back > b && back < mid && line_kind(text + back, text + len) != kmid)
            return run_boundary(text, len, back, line_start_after(text, len, mid - d + step));
    }
    return mid;
}

/* scan from pos, splitting long runs over two threads */
static int
scan_all(Out *o, const ScanCtx *base, int threads, Py_ssize_t pos, int64_t *line,
         Py_ssize_t *stop)
{
    const unsigned char *text = base->text;
    Py_ssize_t len = base->len, b, mid;
    ScanCtx c0 = *base;
    Half *h;
    Job job;
    volatile int abort_flag = 0;
    int rc, rc0;

    b = line_start_after(text, len, len - pos > base->seq_bytes ? pos + base->seq_bytes : len);
    c0.abort_flag = NULL;
    rc = scan_range(o, &c0, pos, b, line, stop);
    if (rc != SCAN_END || b >= len)
        return rc;
    if (threads < 2 || len - b < base->par_bytes)
        return scan_range(o, &c0, b, len, line, stop);
    mid = split_point(text, len, b);
    if (mid >= len)
        return scan_range(o, &c0, b, len, line, stop);

    h = (Half *)calloc(1, sizeof(Half));
    if (h == NULL || out_init(&h->out, 1) < 0) {
        if (h) {
            out_free(&h->out);
            free(h);
        }
        return scan_range(o, &c0, b, len, line, stop);
    }
    h->ctx = *base;
    h->ctx.abort_flag = &abort_flag;
    h->pos = mid;
    h->end = len;
    h->line = 1;
    if (!job_start(&job, half_run, h)) {
        out_free(&h->out);
        free(h);
        return scan_range(o, &c0, b, len, line, stop);
    }
    base->stats->splits++;
    rc0 = scan_range(o, &c0, b, mid, line, stop);
    if (rc0 != SCAN_END)
        abort_flag = 1;
    job_join(&job);
    if (rc0 != SCAN_END) {
        base->stats->aborted++;
        rc = rc0;
    }
    else if (h->rc == SCAN_OOM || h->rc == SCAN_ABORT || !merge_valid(o, &h->out)) {
        base->stats->reread++;
        rc = scan_range(o, &c0, mid, len, line, stop);
    }
    else if (merge(o, &h->out, *line - 1, base->stats) < 0) {
        rc = SCAN_OOM;
    }
    else {
        base->stats->merged++;
        rc = h->rc;
        *stop = h->stop;
        *line = h->line + *line - 1;
    }
    out_free(&h->out);
    free(h);
    return rc;
}

/* ------------------------------------------------------------------ Block */

typedef struct {
    PyObject_HEAD
    char *p;
    Py_ssize_t n;
    size_t cap;
    int mapped;
} BlockObject;

static char empty_block[8];

static int
Block_getbuffer(BlockObject *self, Py_buffer *view, int flags)
{
    return PyBuffer_FillInfo(view, (PyObject *)self, self->p ? self->p : empty_block,
                             self->n, 0, flags);
}

static void
Block_dealloc(BlockObject *self)
{
    if (self->p)
        mem_free(self->p, self->cap, self->mapped);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static PyBufferProcs Block_as_buffer = {(getbufferproc)Block_getbuffer, NULL};

static PyTypeObject BlockType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "wfbridge._fastobj.Block",
    .tp_basicsize = sizeof(BlockObject),
    .tp_dealloc = (destructor)Block_dealloc,
    .tp_as_buffer = &Block_as_buffer,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Memory filled by the scanner, exported as a writable buffer.",
};

/* hand a buffer's memory to a new Block (the buffer is left empty) */
static PyObject *
block_from(Buf *b)
{
    BlockObject *blk = PyObject_New(BlockObject, &BlockType);
    if (blk == NULL)
        return NULL;
    if (b->p && b->n < b->cap) {
        /* give back what is not used (populated ahead, or doubled) */
#ifdef WF_MAP
        if (b->mapped) {
            size_t page = 4096, keep = (b->n + page - 1) / page * page;
            if (keep == 0)
                keep = page;
            if (keep < b->cap) {
                void *m = mremap(b->p, b->cap, keep, 0);
                if (m != MAP_FAILED) {
                    b->p = (char *)m;
                    b->cap = keep;
                }
            }
        }
        else
#endif
        {
            char *p = (char *)realloc(b->p, b->n ? b->n : 1);
            if (p) {
                b->p = p;
                b->cap = b->n ? b->n : 1;
            }
        }
    }
    blk->p = b->p;
    blk->n = (Py_ssize_t)b->n;
    blk->cap = b->cap;
    blk->mapped = b->mapped;
    b->p = NULL;
    b->n = b->cap = b->lim = 0;
    b->mapped = 0;
    return (PyObject *)blk;
}

/* ------------------------------------------------------------------ Scanner */

typedef struct {
    PyObject_HEAD
    Out out;
    KwTable stop;
    int threads;
    Py_ssize_t seq_bytes, par_bytes;
    Stats stats;
    int ready;
    int busy;       /* scan() runs without the GIL: no other call meanwhile */
} ScannerObject;

static void
Scanner_dealloc(ScannerObject *self)
{
    int i;
    if (self->ready)
        out_free(&self->out);
    for (i = 0; i < self->stop.n; i++)
        PyMem_Free(self->stop.name[i]);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static int
Scanner_init(ScannerObject *self, PyObject *args, PyObject *kwds)
{
    static char *kwlist[] = {"stop", "threads", "seq_bytes", "par_bytes", NULL};
    PyObject *stop, *seq;
    int threads = 1;
    Py_ssize_t i, n, seq_bytes = SEQ_BYTES, par_bytes = PAR_BYTES;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "O|inn", kwlist, &stop, &threads, &seq_bytes,
                                     &par_bytes))
        return -1;
    if (self->busy) {
        PyErr_SetString(PyExc_RuntimeError, "Scanner is in use by another thread");
        return -1;
    }
    if (seq_bytes < 0 || par_bytes < 2) {
        PyErr_SetString(PyExc_ValueError, "seq_bytes must be >= 0 and par_bytes >= 2");
        return -1;
    }
    self->seq_bytes = seq_bytes;
    self->par_bytes = par_bytes;
    memset(&self->stats, 0, sizeof(self->stats));
    if (self->ready)
        out_free(&self->out);
    for (i = 0; i < self->stop.n; i++)
        PyMem_Free(self->stop.name[i]);
    self->stop.n = 0;
    self->ready = 0;
    seq = PySequence_Fast(stop, "stop must be a sequence of keywords");
    if (seq == NULL)
        return -1;
    n = PySequence_Fast_GET_SIZE(seq);
    if (n > MAX_KW) {
        Py_DECREF(seq);
        PyErr_SetString(PyExc_ValueError, "too many stop keywords");
        return -1;
    }
    for (i = 0; i < n; i++) {
        Py_ssize_t sz;
        const char *s = PyUnicode_AsUTF8AndSize(PySequence_Fast_GET_ITEM(seq, i), &sz);
        char *copy;
        if (s == NULL) {
            Py_DECREF(seq);
            return -1;
        }
        copy = (char *)PyMem_Malloc((size_t)sz + 1);
        if (copy == NULL) {
            Py_DECREF(seq);
            PyErr_NoMemory();
            return -1;
        }
        memcpy(copy, s, (size_t)sz + 1);
        self->stop.name[self->stop.n] = copy;
        self->stop.len[self->stop.n] = (size_t)sz;
        self->stop.n++;
    }
    Py_DECREF(seq);
    self->threads = threads;
    if (out_init(&self->out, 0) < 0) {
        out_free(&self->out);
        PyErr_NoMemory();
        return -1;
    }
    self->ready = 1;
    return 0;
}

static int
ready(ScannerObject *self)
{
    if (self->busy) {
        PyErr_SetString(PyExc_RuntimeError, "Scanner is in use by another thread");
        return 0;
    }
    if (!self->ready) {
        PyErr_SetString(PyExc_RuntimeError, "Scanner not initialised");
        return 0;
    }
    return 1;
}

/* The UCS-1 bytes of a str of kind 1, of a bytes object, or of any other object with
 * a simple buffer (an ASCII file's memory map, read without decoding it). A TextView
 * holds such a buffer until text_release; str and bytes need no release. */
typedef struct {
    const unsigned char *data;
    Py_ssize_t len;
    Py_buffer buf;
    int held;
} TextView;

static int
text_get(PyObject *obj, TextView *tv)
{
    tv->held = 0;
    if (PyUnicode_Check(obj)) {
        if (PyUnicode_READY(obj) < 0)
            return -1;
        if (PyUnicode_KIND(obj) != PyUnicode_1BYTE_KIND) {
            PyErr_SetString(PyExc_ValueError, "text must be Latin-1 (use ucs1())");
            return -1;
        }
        tv->data = PyUnicode_1BYTE_DATA(obj);
        tv->len = PyUnicode_GET_LENGTH(obj);
        return 0;
    }
    if (PyBytes_Check(obj)) {
        tv->data = (const unsigned char *)PyBytes_AS_STRING(obj);
        tv->len = PyBytes_GET_SIZE(obj);
        return 0;
    }
    if (PyObject_CheckBuffer(obj)) {
        if (PyObject_GetBuffer(obj, &tv->buf, PyBUF_SIMPLE) < 0)
            return -1;
        tv->held = 1;
        tv->data = (const unsigned char *)tv->buf.buf;
        tv->len = tv->buf.len;
        return 0;
    }
    PyErr_SetString(PyExc_TypeError, "text must be str, bytes or a buffer");
    return -1;
}

static void
text_release(TextView *tv)
{
    if (tv->held) {
        PyBuffer_Release(&tv->buf);
        tv->held = 0;
    }
}

/* A tuple of n new references, taken (released on failure; NULL ones mean an error is
 * set): what Py_BuildValue("(N...)") makes, without parsing a format per call. */
static PyObject *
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

static PyObject *
events_list(Out *o)
{
    Py_ssize_t n = (Py_ssize_t)(o->events.n / (5 * sizeof(int64_t))), i;
    const int64_t *e = (const int64_t *)o->events.p;
    PyObject *list = PyList_New(n);
    if (list == NULL)
        return NULL;
    for (i = 0; i < n; i++, e += 5) {
        PyObject *t = tuple_steal(5, LL(e[0]), LL(e[1]), LL(e[2]), LL(e[3]), LL(e[4]));
        if (t == NULL) {
            Py_DECREF(list);
            return NULL;
        }
        PyList_SET_ITEM(list, i, t);
    }
    o->events.n = 0;
    return list;
}

PyDoc_STRVAR(Scanner_scan_doc,
"scan(text, pos, line) -> (stop, stop_line, events)\n\n"
"Parse from pos (a statement start on physical line `line`) until the first\n"
"line the general reader must read (stop) or the end of the text. events is a\n"
"list of (type, first, count, line, col): type 0-3 a run of v/vt/vn/vp rows\n"
"first..first+count, 4-6 a run of f/l/p elements, 7 a deferred region\n"
"text[first:count] starting on `line`.");

static PyObject *
Scanner_scan(ScannerObject *self, PyObject *args)
{
    PyObject *text, *events;
    Py_ssize_t pos, stop = 0;
    long long line_in;
    int64_t line;
    int rc;
    ScanCtx c;
    TextView tv;
    if (!ready(self) || !PyArg_ParseTuple(args, "OnL", &text, &pos, &line_in))
        return NULL;
    if (text_get(text, &tv) < 0)
        return NULL;
    c.text = tv.data;
    c.len = tv.len;
    if (pos < 0 || pos > c.len) {
        text_release(&tv);
        PyErr_SetString(PyExc_ValueError, "pos out of range");
        return NULL;
    }
    c.stop = &self->stop;
    c.abort_flag = NULL;
    c.seq_bytes = self->seq_bytes;
    c.par_bytes = self->par_bytes;
    c.stats = &self->stats;
    line = line_in;
    Py_INCREF(text);
    self->busy = 1;
    Py_BEGIN_ALLOW_THREADS
    rc = scan_all(&self->out, &c, self->threads, pos, &line, &stop);
    Py_END_ALLOW_THREADS
    self->busy = 0;
    text_release(&tv);
    Py_DECREF(text);
    if (rc == SCAN_OOM) {
        self->out.oom = 0;
        return PyErr_NoMemory();
    }
    events = events_list(&self->out);
    if (events == NULL)
        return NULL;
    return tuple_steal(3, PyLong_FromSsize_t(stop), LL(line), events);
}

PyDoc_STRVAR(Scanner_extent_doc,
"extent(text, pos) -> (end, lines)\n\n"
"The region the general reader reads from pos: lines up to one whose last\n"
"character other than blanks and carriage returns is not a backslash (surely a\n"
"statement end), or the end of the text.");

static PyObject *
Scanner_extent(ScannerObject *self, PyObject *args)
{
    PyObject *text;
    Py_ssize_t pos, len;
    const unsigned char *data;
    long long lines = 0;
    TextView tv;
    if (!PyArg_ParseTuple(args, "On", &text, &pos))
        return NULL;
    if (text_get(text, &tv) < 0)
        return NULL;
    data = tv.data;
    len = tv.len;
    while (pos < len) {
        const unsigned char *ls = data + pos, *nl, *t;
        nl = (const unsigned char *)memchr(ls, '\n', (size_t)(len - pos));
        t = nl ? nl : data + len;
        pos = nl ? (Py_ssize_t)(nl - data) + 1 : len;
        lines++;
        /* blanks and carriage returns: a '\' before them may still continue */
        while (t > ls && (is_ws(t[-1]) || t[-1] == '\r'))
            t--;
        if (!(t > ls && t[-1] == '\\'))
            break;
    }
    text_release(&tv);
    return Py_BuildValue("(nL)", pos, lines);
}

static int
get_buffer(PyObject *obj, Py_buffer *view, size_t itemsize)
{
    if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS) < 0)
        return -1;
    if (itemsize && view->len % (Py_ssize_t)itemsize) {
        PyBuffer_Release(view);
        PyErr_SetString(PyExc_ValueError, "buffer size is not a multiple of the item size");
        return -1;
    }
    return 0;
}

PyDoc_STRVAR(Scanner_add_vertices_doc,
"add_vertices(kind, rows, arity): append rows the general reader read\n"
"(float64 rows of the kind's width, uint8 arity; v colours become NaN).");

static PyObject *
Scanner_add_vertices(ScannerObject *self, PyObject *args)
{
    int kind;
    PyObject *rows, *arity;
    Py_buffer r, a;
    Py_ssize_t n, i;
    Out *o = &self->out;
    if (!ready(self) || !PyArg_ParseTuple(args, "iOO", &kind, &rows, &arity))
        return NULL;
    if (kind < 0 || kind > 3) {
        PyErr_SetString(PyExc_ValueError, "bad vertex kind");
        return NULL;
    }
    if (get_buffer(rows, &r, VWIDTH[kind] * sizeof(double)) < 0)
        return NULL;
    if (get_buffer(arity, &a, 1) < 0) {
        PyBuffer_Release(&r);
        return NULL;
    }
    n = a.len;
    if (r.len != n * VWIDTH[kind] * (Py_ssize_t)sizeof(double)) {
        PyErr_SetString(PyExc_ValueError, "rows and arity differ in length");
        goto fail;
    }
    if (buf_grow(&o->vrow[kind], (size_t)r.len) < 0 || buf_grow(&o->varity[kind], (size_t)n) < 0 ||
        (kind == K_V && buf_grow(&o->vcolor, (size_t)n * 3 * sizeof(double)) < 0)) {
        PyErr_NoMemory();
        goto fail;
    }
    memcpy(o->vrow[kind].p + o->vrow[kind].n, r.buf, (size_t)r.len);
    o->vrow[kind].n += (size_t)r.len;
    memcpy(o->varity[kind].p + o->varity[kind].n, a.buf, (size_t)n);
    o->varity[kind].n += (size_t)n;
    if (kind == K_V) {
        double *c = BUF_AT(o->vcolor, double);
        for (i = 0; i < 3 * n; i++)
            c[i] = Py_NAN;
        o->vcolor.n += (size_t)n * 3 * sizeof(double);
    }
    o->nv[kind] += n;
    PyBuffer_Release(&r);
    PyBuffer_Release(&a);
    Py_RETURN_NONE;
fail:
    PyBuffer_Release(&r);
    PyBuffer_Release(&a);
    return NULL;
}

PyDoc_STRVAR(Scanner_add_polygons_doc,
"add_polygons(kind, corners, sizes, states, lines): append elements the\n"
"general reader read (int64 flat corners, int64 sizes, int32 states, int64\n"
"lines); kind 0 f, 1 l, 2 p.");

static PyObject *
Scanner_add_polygons(ScannerObject *self, PyObject *args)
{
    int k;
    PyObject *co, *so, *sto, *lo;
    Py_buffer c, s, st, l;
    Py_ssize_t n, i;
    int64_t *off, acc;
    const int64_t *sz;
    Out *o = &self->out;
    int got = 0;
    if (!ready(self) || !PyArg_ParseTuple(args, "iOOOO", &k, &co, &so, &sto, &lo))
        return NULL;
    if (k < 0 || k > 2) {
        PyErr_SetString(PyExc_ValueError, "bad polygon kind");
        return NULL;
    }
    if (get_buffer(co, &c, 3 * sizeof(int64_t)) < 0)
        return NULL;
    got = 1;
    if (get_buffer(so, &s, sizeof(int64_t)) < 0)
        goto fail;
    got = 2;
    if (get_buffer(sto, &st, sizeof(int32_t)) < 0)
        goto fail;
    got = 3;
    if (get_buffer(lo, &l, sizeof(int64_t)) < 0)
        goto fail;
    got = 4;
    n = s.len / (Py_ssize_t)sizeof(int64_t);
    if (st.len != n * (Py_ssize_t)sizeof(int32_t) || l.len != n * (Py_ssize_t)sizeof(int64_t)) {
        PyErr_SetString(PyExc_ValueError, "sizes, states and lines differ in length");
        goto fail;
    }
    sz = (const int64_t *)s.buf;
    acc = 0;
    for (i = 0; i < n; i++)
        acc += sz[i];
    if (acc * 3 * (Py_ssize_t)sizeof(int64_t) != c.len) {
        PyErr_SetString(PyExc_ValueError, "sizes do not add up to the corners");
        goto fail;
    }
    if (buf_grow(&o->corners[k], (size_t)c.len) < 0 ||
        buf_grow(&o->offsets[k], (size_t)n * sizeof(int64_t)) < 0 ||
        buf_grow(&o->state[k], (size_t)st.len) < 0 || buf_grow(&o->pline[k], (size_t)l.len) < 0) {
        PyErr_NoMemory();
        goto fail;
    }
    memcpy(o->corners[k].p + o->corners[k].n, c.buf, (size_t)c.len);
    o->corners[k].n += (size_t)c.len;
    off = BUF_AT(o->offsets[k], int64_t);
    for (i = 0; i < n; i++) {
        o->nc[k] += sz[i];
        off[i] = o->nc[k];
    }
    o->offsets[k].n += (size_t)n * sizeof(int64_t);
    memcpy(o->state[k].p + o->state[k].n, st.buf, (size_t)st.len);
    o->state[k].n += (size_t)st.len;
    memcpy(o->pline[k].p + o->pline[k].n, l.buf, (size_t)l.len);
    o->pline[k].n += (size_t)l.len;
    o->np[k] += n;
    PyBuffer_Release(&c);
    PyBuffer_Release(&s);
    PyBuffer_Release(&st);
    PyBuffer_Release(&l);
    Py_RETURN_NONE;
fail:
    if (got > 0)
        PyBuffer_Release(&c);
    if (got > 1)
        PyBuffer_Release(&s);
    if (got > 2)
        PyBuffer_Release(&st);
    if (got > 3)
        PyBuffer_Release(&l);
    return NULL;
}

static PyObject *
Scanner_fill_state(ScannerObject *self, PyObject *args)
{
    int k, sid;
    Py_ssize_t lo, hi, i;
    int32_t *s;
    if (!ready(self) || !PyArg_ParseTuple(args, "inni", &k, &lo, &hi, &sid))
        return NULL;
    if (k < 0 || k > 2 || lo < 0 || hi < lo || hi > self->out.np[k]) {
        PyErr_SetString(PyExc_ValueError, "fill_state: bad range");
        return NULL;
    }
    s = (int32_t *)self->out.state[k].p;
    for (i = lo; i < hi; i++)
        s[i] = sid;
    Py_RETURN_NONE;
}

static PyObject *
Scanner_stats(ScannerObject *self, PyObject *Py_UNUSED(ignored))
{
    Stats *s = &self->stats;
    return Py_BuildValue("{sLsLsLsLsL}", "splits", s->splits, "merged", s->merged,
                         "adopted", s->adopted, "reread", s->reread, "aborted", s->aborted);
}

static PyObject *
Scanner_counts(ScannerObject *self, PyObject *Py_UNUSED(ignored))
{
    Out *o = &self->out;
    if (!ready(self))
        return NULL;
    return tuple_steal(7, LL(o->nv[0]), LL(o->nv[1]), LL(o->nv[2]), LL(o->nv[3]),
                       LL(o->np[0]), LL(o->np[1]), LL(o->np[2]));
}

PyDoc_STRVAR(Scanner_take_doc,
"take() -> tuple of 21 buffers: v, vt, vn, vp rows; their arities; v colours;\n"
"then for f, l, p: corners, offsets, states, lines. The scanner starts empty.");

static PyObject *
Scanner_take(ScannerObject *self, PyObject *Py_UNUSED(ignored))
{
    Out *o = &self->out;
    PyObject *t;
    int k, i = 0;
    if (!ready(self))
        return NULL;
    t = PyTuple_New(21);
    if (t == NULL)
        return NULL;
#define PUT(buf) do { PyObject *b_ = block_from(&(buf)); \
        if (b_ == NULL) { Py_DECREF(t); return NULL; } PyTuple_SET_ITEM(t, i++, b_); } while (0)
    for (k = 0; k < 4; k++)
        PUT(o->vrow[k]);
    for (k = 0; k < 4; k++)
        PUT(o->varity[k]);
    PUT(o->vcolor);
    for (k = 0; k < 3; k++) {
        PUT(o->corners[k]);
        PUT(o->offsets[k]);
        PUT(o->state[k]);
        PUT(o->pline[k]);
    }
#undef PUT
    out_free(o);
    if (out_init(o, 0) < 0) {
        self->ready = 0;
        Py_DECREF(t);
        return PyErr_NoMemory();
    }
    return t;
}

static PyMethodDef Scanner_methods[] = {
    {"scan", (PyCFunction)Scanner_scan, METH_VARARGS, Scanner_scan_doc},
    {"extent", (PyCFunction)Scanner_extent, METH_VARARGS, Scanner_extent_doc},
    {"add_vertices", (PyCFunction)Scanner_add_vertices, METH_VARARGS, Scanner_add_vertices_doc},
    {"add_polygons", (PyCFunction)Scanner_add_polygons, METH_VARARGS, Scanner_add_polygons_doc},
    {"fill_state", (PyCFunction)Scanner_fill_state, METH_VARARGS,
     "fill_state(kind, lo, hi, sid): set the state of elements lo..hi"},
    {"counts", (PyCFunction)Scanner_counts, METH_NOARGS,
     "counts() -> (v, vt, vn, vp, f, l, p)"},
    {"take", (PyCFunction)Scanner_take, METH_NOARGS, Scanner_take_doc},
    {"stats", (PyCFunction)Scanner_stats, METH_NOARGS,
     "stats() -> how the two-thread splits went (for tests and tuning)"},
    {NULL}
};

static PyTypeObject ScannerType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "wfbridge._fastobj.Scanner",
    .tp_basicsize = sizeof(ScannerObject),
    .tp_dealloc = (destructor)Scanner_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Scanner(stop, threads=1, seq_bytes=1 MiB, par_bytes=4 MiB): the native fast\n"
              "path of the reader. After seq_bytes parsed alone, a run with at least\n"
              "par_bytes left is split over two threads (when threads > 1).",
    .tp_methods = Scanner_methods,
    .tp_init = (initproc)Scanner_init,
    .tp_new = PyType_GenericNew,
};

/* ------------------------------------------------------------------ writing */

static const char DIGITS2[] =
    "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
    "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
    "8081828384858687888990919293949596979899";

static inline int
ndigits(uint64_t v)
{
    int n = 1;
    while (v >= 10000) {
        v /= 10000;
        n += 4;
    }
    return n + (v >= 10) + (v >= 100) + (v >= 1000);
}

/* decimal digits of v into out; returns the count */
static inline int
utoa(uint64_t v, char *out)
{
    int n = ndigits(v);
    char *p = out + n;
    while (v >= 100) {
        unsigned d = (unsigned)(v % 100) * 2;
        v /= 100;
        *--p = DIGITS2[d + 1];
        *--p = DIGITS2[d];
    }
    if (v >= 10) {
        unsigned d = (unsigned)v * 2;
        *--p = DIGITS2[d + 1];
        *--p = DIGITS2[d];
    }
    else {
        *--p = (char)('0' + v);
    }
    return n;
}

static inline int
itoa64(int64_t x, char *out)
{
    if (x < 0) {
        out[0] = '-';
        return 1 + utoa((uint64_t)0 - (uint64_t)x, out + 1);
    }
    if (x == 0) {
        out[0] = '0';
        return 1;
    }
    return utoa((uint64_t)x, out);
}

/* repr(x) without a trailing ".0", or -1 when the fast path does not apply */
static int
fast_repr(double x, char *out)
{
#if WF_EXACT_FP
    double ax = fabs(x), y, back;
    int e2, K, s, L, n, decpt, tries;
    uint64_t m = 0;
    char dig[24], *p = out;

    if (x == 0) {
        if (signbit(x)) {
            out[0] = '-';
            out[1] = '0';
            return 2;
        }
        out[0] = '0';
        return 1;
    }
    if (!(ax >= 1e-7 && ax < 1e36))
        return -1;                      /* also nan and inf */
    (void)frexp(ax, &e2);
    K = (int)floor((e2 - 1) * 0.30102999566398120);   /* log10(ax) or one less */
    for (tries = 0; tries < 2; tries++) {
        s = 14 - K;
        if (s > 22 || s < -22)
            return -1;
        y = s >= 0 ? ax * P10[s] : ax / P10[-s];
        if (y < 1000000000000000.5)
            break;                      /* m <= 10^15: at most 15 digits (or 10^15) */
        K++;                            /* the estimate was one decade low */
    }
    if (!(y < 1000000000000000.5))
        return -1;
    m = (uint64_t)(y + 0.5);
    if (m == 0)
        return -1;
    back = s >= 0 ? (double)m / P10[s] : (double)m * P10[-s];
    if (back != ax)
        return -1;
    L = ndigits(m);
    decpt = L - s;
    /* strip trailing zeros before making digits */
    if (m % 100000000 == 0)
        m /= 100000000;
    if (m % 10000 == 0)
        m /= 10000;
    if (m % 100 == 0)
        m /= 100;
    if (m % 10 == 0)
        m /= 10;
    n = utoa(m, dig);
    if (x < 0)
        *p++ = '-';
    if (decpt <= -4 || decpt > 16) {
        int e = decpt - 1;
        *p++ = dig[0];
        if (n > 1) {
            *p++ = '.';
            memcpy(p, dig + 1, (size_t)(n - 1));
            p += n - 1;
        }
        *p++ = 'e';
        *p++ = e < 0 ? '-' : '+';
        if (e < 0)
            e = -e;
        if (e < 10)
            *p++ = '0';
        p += utoa((uint64_t)e, p);
    }
    else if (decpt <= 0) {
        *p++ = '0';
        *p++ = '.';
        memset(p, '0', (size_t)(-decpt));
        p += -decpt;
        memcpy(p, dig, (size_t)n);
        p += n;
    }
    else if (decpt >= n) {
        memcpy(p, dig, (size_t)n);
        p += n;
        memset(p, '0', (size_t)(decpt - n));
        p += decpt - n;
    }
    else {
        memcpy(p, dig, (size_t)decpt);
        p += decpt;
        *p++ = '.';
        memcpy(p, dig + decpt, (size_t)(n - decpt));
        p += n - decpt;
    }
    return (int)(p - out);
#else
    (void)x;
    (void)out;
    return -1;
#endif
}

/* the slow path, with the GIL: PyOS_double_to_string 'r' */
static int
slow_repr(double x, char *out)
{
    char *s = PyOS_double_to_string(x, 'r', 0, 0, NULL);
    size_t n;
    if (s == NULL)
        return -1;
    n = strlen(s);
    if (n > 32)
        n = 32;
    memcpy(out, s, n);
    PyMem_Free(s);
    return (int)n;
}

typedef struct {
    const char *prefix;
    Py_ssize_t plen;
    const double *vals;
    int width;
    const unsigned char *arity;
    const double *color;   /* v only, may be NULL */
    int is_v;
} VFmt;

#define ROW_MAX (8 * 40 + 64)

/* format rows r0..r1; without the GIL stop at the first number the fast path
 * cannot write (*done = rows written); returns -1 on out of memory */
static int
fmt_vrows(const VFmt *f, Py_ssize_t r0, Py_ssize_t r1, Buf *out, int gil, Py_ssize_t *done)
{
    Py_ssize_t r;
    for (r = r0; r < r1; r++) {
        double cols[7];
        int nc = 0, a = f->arity[r], i;
        const double *row = f->vals + (size_t)r * (size_t)f->width;
        char *p, *start;
        if (f->is_v) {
            const double *c = f->color ? f->color + (size_t)r * 3 : NULL;
            double cnan[3] = {Py_NAN, Py_NAN, Py_NAN};
            if (c == NULL)
                c = cnan;
            if (a == 3 || a == 4 || a == 6 || a == 7) {
                cols[0] = row[0];
                cols[1] = row[1];
                cols[2] = row[2];
                nc = 3;
                if (a == 4 || a == 7)
                    cols[nc++] = row[3];
                if (a >= 6) {
                    cols[nc++] = c[0];
                    cols[nc++] = c[1];
                    cols[nc++] = c[2];
                }
            }
        }
        else if (a > 0) {
            nc = a < f->width ? a : f->width;
            for (i = 0; i < nc; i++)
                cols[i] = row[i];
        }
        if (buf_grow(out, (size_t)(f->plen + ROW_MAX)) < 0)
            return -1;
        start = p = out->p + out->n;
        memcpy(p, f->prefix, (size_t)f->plen);
        p += f->plen;
        for (i = 0; i < nc; i++) {
            int k;
            if (i)
                *p++ = ' ';
            k = fast_repr(cols[i], p);
            if (k < 0) {
                if (!gil) {
                    *done = r - r0;
                    return 0;
                }
                k = slow_repr(cols[i], p);
                if (k < 0)
                    return -1;
            }
            p += k;
        }
        *p++ = '\n';
        out->n += (size_t)(p - start);
    }
    *done = r1 - r0;
    return 0;
}

typedef struct {
    const VFmt *f;
    Py_ssize_t r0, r1, done;
    Buf out;
    int rc;
} VPart;

static void
vpart_run(void *p)
{
    VPart *v = (VPart *)p;
    v->rc = fmt_vrows(v->f, v->r0, v->r1, &v->out, 0, &v->done);
}

static PyObject *
buf_to_str(Buf *parts, int n)
{
    size_t total = 0;
    int i;
    PyObject *s;
    char *d;
    for (i = 0; i < n; i++)
        total += parts[i].n;
    s = PyUnicode_New((Py_ssize_t)total, 127);
    if (s == NULL)
        return NULL;
    d = (char *)PyUnicode_1BYTE_DATA(s);
    for (i = 0; i < n; i++) {
        if (parts[i].n)
            memcpy(d, parts[i].p, parts[i].n);
        d += parts[i].n;
    }
    return s;
}

#define WRITE_PAR_ROWS 20000

PyDoc_STRVAR(format_vertices_doc,
"format_vertices(prefix, values, width, arity, color, is_v, threads=1) -> str\n\n"
"The lines prefix + numbers + newline of vertex rows (float64, `width` per row),\n"
"each with the numbers its arity says, as wfbridge's writer writes them.");

static PyObject *
format_vertices(PyObject *mod, PyObject *args)
{
    const char *prefix;
    Py_ssize_t plen, n;
    PyObject *vo, *ao, *co, *res = NULL;
    int width, is_v, threads = 1, nparts, k, oom = 0;
    Py_buffer vb, ab, cb;
    int have_c = 0;
    VFmt f;
    VPart parts[2];
    Buf outs[2];
    Job job;
    if (!PyArg_ParseTuple(args, "s#OiOOp|i", &prefix, &plen, &vo, &width, &ao, &co, &is_v,
                          &threads))
        return NULL;
    if (width < 1 || width > 4) {
        PyErr_SetString(PyExc_ValueError, "width must be 1..4");
        return NULL;
    }
    if (get_buffer(vo, &vb, (size_t)width * sizeof(double)) < 0)
        return NULL;
    if (get_buffer(ao, &ab, 1) < 0) {
        PyBuffer_Release(&vb);
        return NULL;
    }
    n = ab.len;
    if (vb.len != n * width * (Py_ssize_t)sizeof(double)) {
        PyErr_SetString(PyExc_ValueError, "values and arity differ in length");
        goto done;
    }
    if (co != Py_None) {
        if (get_buffer(co, &cb, 3 * sizeof(double)) < 0)
            goto done;
        have_c = 1;
        if (cb.len != n * 3 * (Py_ssize_t)sizeof(double)) {
            PyErr_SetString(PyExc_ValueError, "color and arity differ in length");
            goto done;
        }
    }
    f.prefix = prefix;
    f.plen = plen;
    f.vals = (const double *)vb.buf;
    f.width = width;
    f.arity = (const unsigned char *)ab.buf;
    f.color = have_c ? (const double *)cb.buf : NULL;
    f.is_v = is_v;
    nparts = (threads > 1 && n >= WRITE_PAR_ROWS) ? 2 : 1;
    memset(parts, 0, sizeof(parts));
    for (k = 0; k < nparts; k++) {
        parts[k].f = &f;
        parts[k].r0 = n * k / nparts;
        parts[k].r1 = n * (k + 1) / nparts;
    }
    Py_BEGIN_ALLOW_THREADS
    if (nparts == 2 && job_start(&job, vpart_run, &parts[1])) {
        vpart_run(&parts[0]);
        job_join(&job);
    }
    else {
        for (k = 0; k < nparts; k++)
            vpart_run(&parts[k]);
    }
    Py_END_ALLOW_THREADS
    for (k = 0; k < nparts && !oom; k++) {
        Py_ssize_t more;
        if (parts[k].rc < 0) {
            oom = 1;
            break;
        }
        if (parts[k].r0 + parts[k].done < parts[k].r1 &&
            fmt_vrows(&f, parts[k].r0 + parts[k].done, parts[k].r1, &parts[k].out, 1, &more) < 0)
            oom = 1;
    }
    if (!oom) {
        for (k = 0; k < nparts; k++)
            outs[k] = parts[k].out;
        res = buf_to_str(outs, nparts);
    }
    else if (!PyErr_Occurred()) {
        PyErr_NoMemory();
    }
    for (k = 0; k < nparts; k++)
        buf_free(&parts[k].out);
done:
    PyBuffer_Release(&vb);
    PyBuffer_Release(&ab);
    if (have_c)
        PyBuffer_Release(&cb);
    return res;
}

typedef struct {
    const char *prefix;
    Py_ssize_t plen;
    const int64_t *corners;
    Py_ssize_t ncorners;
    const int64_t *offsets;
    Py_ssize_t e0, e1;
    Buf out;
    int rc;
} PPart;

static void
ppart_run(void *arg)
{
    PPart *pp = (PPart *)arg;
    Py_ssize_t e;
    pp->rc = 0;
    for (e = pp->e0; e < pp->e1; e++) {
        int64_t lo = pp->offsets[e], hi = pp->offsets[e + 1], c;
        char *p, *start;
        if (lo < 0 || hi < lo || hi > pp->ncorners) {
            pp->rc = -2;
            return;
        }
        if (buf_grow(&pp->out, (size_t)(pp->plen + 2 + (hi - lo) * 64)) < 0) {
            pp->rc = -1;
            return;
        }
        start = p = pp->out.p + pp->out.n;
        memcpy(p, pp->prefix, (size_t)pp->plen);
        p += pp->plen;
        for (c = lo; c < hi; c++) {
            const int64_t *t = pp->corners + 3 * c;
            /* the writer prints corners + 1 in int64 arithmetic */
            int64_t a = (int64_t)((uint64_t)t[0] + 1), b = (int64_t)((uint64_t)t[1] + 1),
                    d = (int64_t)((uint64_t)t[2] + 1);
            if (c > lo)
                *p++ = ' ';
            p += itoa64(a, p);
            if (b == 0 && d == 0)
                continue;
            *p++ = '/';
            if (b != 0)
                p += itoa64(b, p);
            if (d != 0) {
                *p++ = '/';
                p += itoa64(d, p);
            }
        }
        *p++ = '\n';
        pp->out.n += (size_t)(p - start);
    }
}

PyDoc_STRVAR(format_polygons_doc,
"format_polygons(prefix, corners, offsets, threads=1) -> str\n\n"
"The lines of elements k = 0..len(offsets)-2: prefix, corners\n"
"offsets[k]..offsets[k+1] as v, v/vt, v//vn or v/vt/vn (1-based), newline.");

static PyObject *
format_polygons(PyObject *mod, PyObject *args)
{
    const char *prefix;
    Py_ssize_t plen, n;
    PyObject *co, *oo, *res = NULL;
    Py_buffer cb, ob;
    int threads = 1, nparts, k, bad = 0;
    PPart parts[2];
    Buf outs[2];
    Job job;
    if (!PyArg_ParseTuple(args, "s#OO|i", &prefix, &plen, &co, &oo, &threads))
        return NULL;
    if (get_buffer(co, &cb, 3 * sizeof(int64_t)) < 0)
        return NULL;
    if (get_buffer(oo, &ob, sizeof(int64_t)) < 0) {
        PyBuffer_Release(&cb);
        return NULL;
    }
    n = ob.len / (Py_ssize_t)sizeof(int64_t) - 1;
    if (n < 0)
        n = 0;
    nparts = (threads > 1 && n >= WRITE_PAR_ROWS) ? 2 : 1;
    memset(parts, 0, sizeof(parts));
    for (k = 0; k < nparts; k++) {
        parts[k].prefix = prefix;
        parts[k].plen = plen;
        parts[k].corners = (const int64_t *)cb.buf;
        parts[k].ncorners = cb.len / (Py_ssize_t)(3 * sizeof(int64_t));
        parts[k].offsets = (const int64_t *)ob.buf;
        parts[k].e0 = n * k / nparts;
        parts[k].e1 = n * (k + 1) / nparts;
    }
    Py_BEGIN_ALLOW_THREADS
    if (nparts == 2 && job_start(&job, ppart_run, &parts[1])) {
        ppart_run(&parts[0]);
        job_join(&job);
    }
    else {
        for (k = 0; k < nparts; k++)
            ppart_run(&parts[k]);
    }
    Py_END_ALLOW_THREADS
    for (k = 0; k < nparts; k++) {
        if (parts[k].rc == -1 && !bad) {
            PyErr_NoMemory();
            bad = 1;
        }
        else if (parts[k].rc == -2 && !bad) {
            PyErr_SetString(PyExc_ValueError, "offsets outside the corners");
            bad = 1;
        }
        outs[k] = parts[k].out;
    }
    if (!bad)
        res = buf_to_str(outs, nparts);
    for (k = 0; k < nparts; k++)
        buf_free(&parts[k].out);
    PyBuffer_Release(&cb);
    PyBuffer_Release(&ob);
    return res;
}

/* ------------------------------------------------------------------ helpers */

PyDoc_STRVAR(ucs1_doc,
"ucs1(text) -> str or bytes\n\n"
"text itself when it is stored one byte per character (Latin-1), else bytes\n"
"of the same length with every character above U+00FF replaced by 0x01\n"
"(which no fast-path token accepts, so such lines go to the general reader).");

static PyObject *
ucs1(PyObject *mod, PyObject *text)
{
    Py_ssize_t n, i;
    int kind;
    const void *data;
    PyObject *out;
    unsigned char *d;
    if (!PyUnicode_Check(text)) {
        PyErr_SetString(PyExc_TypeError, "text must be str");
        return NULL;
    }
    if (PyUnicode_READY(text) < 0)
        return NULL;
    kind = PyUnicode_KIND(text);
    if (kind == PyUnicode_1BYTE_KIND) {
        Py_INCREF(text);
        return text;
    }
    n = PyUnicode_GET_LENGTH(text);
    data = PyUnicode_DATA(text);
    out = PyBytes_FromStringAndSize(NULL, n);
    if (out == NULL)
        return NULL;
    d = (unsigned char *)PyBytes_AS_STRING(out);
    for (i = 0; i < n; i++) {
        Py_UCS4 c = PyUnicode_READ(kind, data, i);
        d[i] = c > 0xFF ? 1 : (unsigned char)c;
    }
    return out;
}

static PyObject *
py_parse_float(PyObject *mod, PyObject *arg)
{
    const unsigned char *s, *p;
    Py_ssize_t n;
    double v;
    if (!PyBytes_Check(arg)) {
        PyErr_SetString(PyExc_TypeError, "bytes expected");
        return NULL;
    }
    s = (const unsigned char *)PyBytes_AS_STRING(arg);
    n = PyBytes_GET_SIZE(arg);
    p = s;
    if (!parse_float(&p, s + n, &v) || p != s + n)
        Py_RETURN_NONE;
    return PyFloat_FromDouble(v);
}

static PyObject *
py_repr_float(PyObject *mod, PyObject *arg)
{
    char buf[64];
    double x = PyFloat_AsDouble(arg);
    int n;
    if (x == -1.0 && PyErr_Occurred())
        return NULL;
    n = fast_repr(x, buf);
    if (n < 0)
        n = slow_repr(x, buf);
    if (n < 0)
        return NULL;
    return PyUnicode_FromStringAndSize(buf, n);
}

static PyObject *
py_fast_repr(PyObject *mod, PyObject *arg)
{
    char buf[64];
    double x = PyFloat_AsDouble(arg);
    int n;
    if (x == -1.0 && PyErr_Occurred())
        return NULL;
    n = fast_repr(x, buf);
    if (n < 0)
        Py_RETURN_NONE;
    return PyUnicode_FromStringAndSize(buf, n);
}

/* ------------------------------------------------------------------ free-form lines */

/* The free-form body lines the reader's quick lane reads (wfbridge/reader/quick.py),
 * tokenised: plain lines (no comment, continuation, tab or other white space but
 * spaces) of parm, trim/hole/scrv, end, curv2 and surf whose tokens all have the
 * regular forms (numbers as parse_float reads them, within the float64 range;
 * references [1-9][0-9]{0,17}, loops' curv2 references with an optional '-'). */

enum { FF_PARM, FF_TRIM, FF_HOLE, FF_SCRV, FF_END, FF_CURV2, FF_SURF, FF_CSTYPE, FF_DEG,
       FF_MADE_LOOP };  /* 9-11: trim/hole/scrv made (Loop, top), with a path */

#define FF_MAXW 1024  /* words of a line read here (longer lines: the Python code) */

typedef struct {
    const unsigned char *s[FF_MAXW];
    const unsigned char *e[FF_MAXW];
    int n;
} Words;

/* the space-separated words of [p, end); 0 when the line is not plain or too long */
static int
ff_words(const unsigned char *p, const unsigned char *end, Words *w)
{
    w->n = 0;
    while (p < end) {
        unsigned char c = *p;
        if (c == ' ') {
            p++;
            continue;
        }
        if (w->n == FF_MAXW)
            return 0;
        w->s[w->n] = p;
        while (p < end && *p != ' ') {
            c = *p;
            if (c == '#' || c == '\\' || c == '\t' || c == '\f' || c == '\v' || c == '\r')
                return 0;
            p++;
        }
        w->e[w->n++] = p;
    }
    return 1;
}

static int
ff_is(const Words *w, int i, const char *kw)
{
    size_t n = strlen(kw);
    return (size_t)(w->e[i] - w->s[i]) == n && memcmp(w->s[i], kw, n) == 0;
}

static int
ff_float(const Words *w, int i, double *out)
{
    const unsigned char *p = w->s[i];
    return parse_float(&p, w->e[i], out) && p == w->e[i];
}

/* [1-9][0-9]{0,17}, with a leading '-' when `sign` */
static int
ff_ref(const Words *w, int i, int sign, int64_t *out)
{
    const unsigned char *p = w->s[i], *e = w->e[i];
    int neg = 0;
    int64_t v = 0;
    if (sign && p < e && *p == '-') {
        neg = 1;
        p++;
    }
    if (p >= e || *p < '1' || *p > '9' || e - p > 18)
        return 0;
    for (; p < e; p++) {
        if (!is_digit(*p))
            return 0;
        v = v * 10 + (*p - '0');
    }
    *out = neg ? -v : v;
    return 1;
}

/* bytes of the 0-based int64 references words[first..], and their largest value */
static PyObject *
ff_refs(const Words *w, int first, int64_t *max)
{
    PyObject *b = PyBytes_FromStringAndSize(NULL, (Py_ssize_t)(w->n - first) * 8);
    int64_t *d, v;
    int i;
    if (b == NULL)
        return NULL;
    d = (int64_t *)PyBytes_AS_STRING(b);
    *max = -1;
    for (i = first; i < w->n; i++) {
        if (!ff_ref(w, i, 0, &v)) {
            Py_DECREF(b);
            Py_RETURN_NONE;
        }
        d[i - first] = v - 1;
        if (v - 1 > *max)
            *max = v - 1;
    }
    return b;
}

/* t, no longer tracked by the cyclic GC: a tuple of str, int or float values, which
 * CPython itself stops tracking at the first collection that sees it */
static PyObject *
untracked(PyObject *t)
{
    if (PyObject_GC_IsTracked(t))
        PyObject_GC_UnTrack(t);
    return t;
}

/* words[first..last) as a tuple of floats, but every `ref_every`-th one (counted from
 * first, 1-based; 0: none) a positive whole-number reference as an int; Py_None when a
 * word is not of its form, NULL on error */
static PyObject *
ff_value_tuple(const Words *w, int first, int last, int ref_every)
{
    PyObject *t = PyTuple_New(last - first);
    double x;
    int64_t v;
    int i;
    if (t == NULL)
        return NULL;
    for (i = first; i < last; i++) {
        PyObject *o;
        int ref = ref_every && (i - first + 1) % ref_every == 0;
        if (ref ? !ff_ref(w, i, 1, &v) : !ff_float(w, i, &x)) {
            Py_DECREF(t);
            Py_RETURN_NONE;
        }
        o = ref ? PyLong_FromLongLong((long long)v) : PyFloat_FromDouble(x);
        if (o == NULL) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, i - first, o);
    }
    return t;
}

static PyObject *
ff_float_tuple(const Words *w, int first, int last)
{
    return ff_value_tuple(w, first, last, 0);
}

/* the payload of one line (a new reference), Py_None when the line is not read here
 * (a borrowed-style marker: the caller compares and does not keep it), NULL on error */
static PyObject *
ff_payload(const Words *w, int *code)
{
    int64_t max, v;
    int i;
    if (ff_is(w, 0, "parm")) {
        PyObject *vals, *res;
        if (w->n < 4 || !(ff_is(w, 1, "u") || ff_is(w, 1, "v")))
            Py_RETURN_NONE;
        vals = ff_float_tuple(w, 2, w->n);
        if (vals == NULL || vals == Py_None)
            return vals;
        *code = FF_PARM;
        res = tuple_steal(2, PyUnicode_FromStringAndSize((const char *)w->s[1], 1), vals);
        return res;
    }
    if (ff_is(w, 0, "trim") || ff_is(w, 0, "hole") || ff_is(w, 0, "scrv")) {
        PyObject *t;
        if (w->n < 4 || (w->n - 1) % 3)
            Py_RETURN_NONE;
        t = ff_value_tuple(w, 1, w->n, 3);  /* u0 u1 curv2, ...: every third a reference */
        if (t == NULL || t == Py_None)
            return t;
        *code = ff_is(w, 0, "trim") ? FF_TRIM : ff_is(w, 0, "hole") ? FF_HOLE : FF_SCRV;
        return t;
    }
    if (ff_is(w, 0, "end")) {
        if (w->n != 1)
            Py_RETURN_NONE;
        *code = FF_END;
        return PyTuple_New(0);
    }
    if (ff_is(w, 0, "cstype")) {
        PyObject *t;
        if (w->n < 2 || w->n > 3)
            Py_RETURN_NONE;
        for (i = 1; i < w->n; i++) {  /* lower-case words (the reader checks which) */
            const unsigned char *q;
            for (q = w->s[i]; q < w->e[i]; q++)
                if (*q < 'a' || *q > 'z')
                    Py_RETURN_NONE;
        }
        t = PyTuple_New(w->n - 1);
        if (t == NULL)
            return NULL;
        for (i = 1; i < w->n; i++) {
            PyObject *o = PyUnicode_FromStringAndSize((const char *)w->s[i],
                                                      w->e[i] - w->s[i]);
            if (o == NULL) {
                Py_DECREF(t);
                return NULL;
            }
            PyTuple_SET_ITEM(t, i - 1, o);
        }
        *code = FF_CSTYPE;
        return untracked(t);
    }
    if (ff_is(w, 0, "deg")) {
        PyObject *t;
        if (w->n < 2 || w->n > 3)
            Py_RETURN_NONE;
        t = PyTuple_New(w->n - 1);
        if (t == NULL)
            return NULL;
        for (i = 1; i < w->n; i++) {  /* [0-9]{1,18} */
            const unsigned char *q;
            PyObject *o;
            v = 0;
            if (w->e[i] - w->s[i] > 18) {
                Py_DECREF(t);
                Py_RETURN_NONE;
            }
            for (q = w->s[i]; q < w->e[i]; q++) {
                if (!is_digit(*q)) {
                    Py_DECREF(t);
                    Py_RETURN_NONE;
                }
                v = v * 10 + (*q - '0');
            }
            o = PyLong_FromLongLong((long long)v);
            if (o == NULL) {
                Py_DECREF(t);
                return NULL;
            }
            PyTuple_SET_ITEM(t, i - 1, o);
        }
        *code = FF_DEG;
        return untracked(t);
    }
    if (ff_is(w, 0, "curv2") || ff_is(w, 0, "surf")) {
        int surf = ff_is(w, 0, "surf");
        PyObject *rng = NULL, *refs;
        if (w->n < (surf ? 6 : 3))
            Py_RETURN_NONE;
        if (surf) {
            rng = ff_float_tuple(w, 1, 5);
            if (rng == NULL || rng == Py_None)
                return rng;
            untracked(rng);
        }
        refs = ff_refs(w, surf ? 5 : 1, &max);
        if (refs == NULL || refs == Py_None) {
            Py_XDECREF(rng);
            return refs;
        }
        *code = surf ? FF_SURF : FF_CURV2;
        if (surf)
            return tuple_steal(3, rng, refs, LL(max));
        return tuple_steal(2, refs, LL(max));
    }
    Py_RETURN_NONE;
}

/* The model classes freeform_lines() makes (register_classes): frozen dataclasses with
 * __slots__ (Location, Attribute), made as their __init__ makes them: every field set
 * (a new reference each), nothing else. */
typedef struct {
    PyTypeObject *type;
    Py_ssize_t off[4];
} SlotClass;

static SlotClass ff_location = {NULL, {0}}, ff_attribute = {NULL, {0}}, ff_parm = {NULL, {0}};
static SlotClass ff_loop = {NULL, {0}}, ff_piece = {NULL, {0}};
static PyObject *ff_empty, *ff_cstype_kw, *ff_deg_kw, *ff_array, *ff_loop_kw[3];

/* the offsets of the fields `names` of `cls`, which must be exactly its slots */
static int
slot_class(PyObject *cls, const char *const *names, int n, SlotClass *out)
{
    PyTypeObject *t;
    int i;
    if (!PyType_Check(cls) || !PyType_IS_GC((PyTypeObject *)cls)) {
        PyErr_SetString(PyExc_TypeError, "register_classes: not a class");
        return -1;
    }
    t = (PyTypeObject *)cls;
    if (t->tp_dictoffset != 0 || t->tp_weaklistoffset != 0 || t->tp_itemsize != 0 ||
        t->tp_basicsize != (Py_ssize_t)(sizeof(PyObject) + n * sizeof(PyObject *)) ||
        t->tp_base != &PyBaseObject_Type) {
        PyErr_Format(PyExc_TypeError, "register_classes: %s is not a plain slots class",
                     t->tp_name);
        return -1;
    }
    for (i = 0; i < n; i++) {
        PyObject *d = PyDict_GetItemString(t->tp_dict, names[i]);  /* borrowed */
        PyMemberDef *m;
        if (d == NULL || Py_TYPE(d) != &PyMemberDescr_Type) {
            PyErr_Format(PyExc_TypeError, "register_classes: %s.%s is not a slot",
                         t->tp_name, names[i]);
            return -1;
        }
        m = ((PyMemberDescrObject *)d)->d_member;
        if (m->type != T_OBJECT_EX || (m->flags & READONLY)) {
            PyErr_Format(PyExc_TypeError, "register_classes: %s.%s is not an object slot",
                         t->tp_name, names[i]);
            return -1;
        }
        out->off[i] = m->offset;
    }
    Py_INCREF(cls);
    Py_XSETREF(out->type, t);
    return 0;
}

/* a new instance of c with the fields vals (new references taken here) */
static PyObject *
slot_new(const SlotClass *c, PyObject *const *vals, int n)
{
    PyObject *o = c->type->tp_alloc(c->type, 0);
    int i;
    if (o == NULL)
        return NULL;
    for (i = 0; i < n; i++) {
        Py_INCREF(vals[i]);
        *(PyObject **)((char *)o + c->off[i]) = vals[i];
    }
    return o;
}

PyDoc_STRVAR(register_classes_doc,
"register_classes(Location, Attribute, Parm=None, array=None, Loop=None,\n"
"                 Piece=None)\n\n"
"The classes freeform_lines() makes when it is given a path: wfbridge.diagnostics.\n"
"Location (path, line, col, element) and wfbridge.model.Attribute (keyword, values,\n"
"location), and with Parm and array (numpy.array) wfbridge.model.Parm (direction,\n"
"values, location; values = array(the numbers)), with Loop and Piece wfbridge.model.\n"
"Loop (kind, pieces, location) and Piece (u0, u1, curve): dataclasses whose slots are\n"
"exactly those fields.");

static PyObject *
register_classes(PyObject *mod, PyObject *args)
{
    static const char *const loc_names[] = {"path", "line", "col", "element"};
    static const char *const attr_names[] = {"keyword", "values", "location"};
    static const char *const parm_names[] = {"direction", "values", "location"};
    static const char *const loop_names[] = {"kind", "pieces", "location"};
    static const char *const piece_names[] = {"u0", "u1", "curve"};
    PyObject *parm = Py_None, *array = Py_None, *loop = Py_None, *piece = Py_None;
    PyObject *loc, *attr;
    if (!PyArg_ParseTuple(args, "OO|OOOO", &loc, &attr, &parm, &array, &loop, &piece))
        return NULL;
    if (ff_empty == NULL) {
        ff_empty = PyUnicode_InternFromString("");
        ff_cstype_kw = PyUnicode_InternFromString("cstype");
        ff_deg_kw = PyUnicode_InternFromString("deg");
        ff_loop_kw[0] = PyUnicode_InternFromString("trim");
        ff_loop_kw[1] = PyUnicode_InternFromString("hole");
        ff_loop_kw[2] = PyUnicode_InternFromString("scrv");
        if (ff_empty == NULL || ff_cstype_kw == NULL || ff_deg_kw == NULL ||
            ff_loop_kw[0] == NULL || ff_loop_kw[1] == NULL || ff_loop_kw[2] == NULL)
            return NULL;
    }
    if (slot_class(loc, loc_names, 4, &ff_location) < 0 ||
        slot_class(attr, attr_names, 3, &ff_attribute) < 0)
        return NULL;
    if (parm != Py_None) {
        if (!PyCallable_Check(array)) {
            PyErr_SetString(PyExc_TypeError, "register_classes: array must be callable");
            return NULL;
        }
        if (slot_class(parm, parm_names, 3, &ff_parm) < 0)
            return NULL;
        Py_INCREF(array);
        Py_XSETREF(ff_array, array);
    }
    if (loop != Py_None && (slot_class(loop, loop_names, 3, &ff_loop) < 0 ||
                            slot_class(piece, piece_names, 3, &ff_piece) < 0))
        return NULL;
    Py_RETURN_NONE;
}

/* Location(path, line, col), not tracked by the cyclic GC: a frozen object of a str and
 * ints can be part of no cycle (as CPython untracks tuples and dicts of such values) */
static PyObject *
ff_make_location(PyObject *path, long long line, int col)
{
    PyObject *vals[4], *o;
    vals[0] = path;
    vals[1] = PyLong_FromLongLong(line);
    vals[2] = PyLong_FromLong(col);
    vals[3] = ff_empty;
    o = (vals[1] == NULL || vals[2] == NULL) ? NULL : slot_new(&ff_location, vals, 4);
    Py_XDECREF(vals[1]);
    Py_XDECREF(vals[2]);
    if (o != NULL && PyObject_GC_IsTracked(o))
        PyObject_GC_UnTrack(o);
    return o;
}

/* (Loop(kind, [Piece(u0, u1, n - 1) ...], loc), the largest n - 1) of a loop payload
 * (u0, u1, n, ...) whose references n are all positive; Py_None when one is not */
static PyObject *
ff_make_loop(int code, PyObject *payload, PyObject *loc)
{
    Py_ssize_t n = PyTuple_GET_SIZE(payload) / 3, i;
    long long top = -1;
    PyObject *pieces, *vals[3], *loop;
    for (i = 0; i < n; i++) {
        long long r = PyLong_AsLongLong(PyTuple_GET_ITEM(payload, 3 * i + 2));
        if (r == -1 && PyErr_Occurred())
            return NULL;
        if (r <= 0)
            Py_RETURN_NONE;
        if (r - 1 > top)
            top = r - 1;
    }
    pieces = PyList_New(n);
    if (pieces == NULL)
        return NULL;
    for (i = 0; i < n; i++) {
        PyObject *idx = PyLong_FromLongLong(
            PyLong_AsLongLong(PyTuple_GET_ITEM(payload, 3 * i + 2)) - 1), *piece;
        if (idx == NULL) {
            Py_DECREF(pieces);
            return NULL;
        }
        vals[0] = PyTuple_GET_ITEM(payload, 3 * i);
        vals[1] = PyTuple_GET_ITEM(payload, 3 * i + 1);
        vals[2] = idx;
        piece = slot_new(&ff_piece, vals, 3);
        Py_DECREF(idx);
        if (piece == NULL) {
            Py_DECREF(pieces);
            return NULL;
        }
        PyList_SET_ITEM(pieces, i, piece);
    }
    vals[0] = ff_loop_kw[code - FF_TRIM];
    vals[1] = pieces;
    vals[2] = loc;
    loop = slot_new(&ff_loop, vals, 3);
    Py_DECREF(pieces);
    if (loop == NULL)
        return NULL;
    return tuple_steal(2, loop, LL(top));
}

PyDoc_STRVAR(make_location_doc,
"make_location(path, line, col) -> Location\n\n"
"Location(path, line, col) as freeform_lines() makes it (after register_classes).");

static PyObject *
make_location(PyObject *mod, PyObject *const *args, Py_ssize_t nargs)
{
    long long line;
    long col;
    if (nargs != 3 || !PyUnicode_Check(args[0]) || !PyLong_CheckExact(args[1]) ||
        !PyLong_CheckExact(args[2]) || ff_location.type == NULL) {
        PyErr_SetString(PyExc_TypeError, "make_location(path: str, line: int, col: int), "
                        "after register_classes");
        return NULL;
    }
    line = PyLong_AsLongLong(args[1]);
    col = PyLong_AsLong(args[2]);
    if ((line == -1 || col == -1) && PyErr_Occurred())
        return NULL;
    if (col < INT_MIN || col > INT_MAX) {
        PyErr_SetString(PyExc_OverflowError, "make_location: col out of range");
        return NULL;
    }
    return ff_make_location(args[0], line, (int)col);
}

PyDoc_STRVAR(freeform_lines_doc,
"freeform_lines(text, pos, line, stop=len(text), path=None) -> (items, pos, line)\n\n"
"Tokenise the free-form lines from pos (a line start on physical line `line`) up\n"
"to the first line it does not read (see above), after the first end line, or at\n"
"stop. items: (code, start, line, col, payload) per line, code 0 parm (direction,\n"
"values), 1-3 trim/hole/scrv (u0, u1, curv2, ...), 4 end (), 5 curv2 (refs, max),\n"
"6 surf ((s0, s1, t0, t1), refs, max), 7 cstype (its lower-case words) and 8 deg\n"
"(its [0-9]{1,18} numbers), refs the bytes of 0-based int64 references; pos and\n"
"line: where it stopped. With `path` (after register_classes), each item is\n"
"(code, start, line, location, payload): the line's Location (path, line, col); for\n"
"cstype and deg the payload is the statement's Attribute, for parm its Parm (when\n"
"registered), their location that.");

static PyObject *
freeform_lines(PyObject *mod, PyObject *args)
{
    PyObject *obj, *items, *res;
    const unsigned char *data, *p, *e, *end;
    Py_ssize_t len, pos;
    long long line;
    Words *w;
    Py_ssize_t stop = PY_SSIZE_T_MAX;
    PyObject *path = Py_None;
    TextView tv;
    if (!PyArg_ParseTuple(args, "OnL|nO", &obj, &pos, &line, &stop, &path))
        return NULL;
    if (path != Py_None && (!PyUnicode_Check(path) || ff_location.type == NULL)) {
        PyErr_SetString(PyExc_TypeError, "freeform_lines: path must be a str, after "
                        "register_classes");
        return NULL;
    }
    if (text_get(obj, &tv) < 0)
        return NULL;
    data = tv.data;
    len = tv.len;
    if (stop < len)
        len = stop < 0 ? 0 : stop;
    if (pos < 0 || pos > len) {
        text_release(&tv);
        PyErr_SetString(PyExc_ValueError, "pos outside the text");
        return NULL;
    }
    w = (Words *)PyMem_Malloc(sizeof(Words));
    items = PyList_New(0);
    if (w == NULL || items == NULL) {
        text_release(&tv);
        PyMem_Free(w);
        Py_XDECREF(items);
        return PyErr_NoMemory();
    }
    end = data + len;
    while (pos < len) {
        PyObject *payload, *item;
        int code = -1, col;
        p = data + pos;
        e = memchr(p, '\n', (size_t)(end - p));
        if (e == NULL)
            e = end;
        {
            const unsigned char *le = (e > p && e[-1] == '\r') ? e - 1 : e;
            if (!ff_words(p, le, w) || w->n == 0)
                break;
        }
        col = (int)(w->s[0] - p) + 1;
        payload = ff_payload(w, &code);
        if (payload == NULL)
            goto fail;
        if (payload == Py_None) {
            Py_DECREF(payload);
            break;
        }
        if (path == Py_None)
            item = tuple_steal(5, PyLong_FromLong(code), PyLong_FromSsize_t(pos), LL(line),
                               PyLong_FromLong(col), payload);
        else {
            PyObject *loc = ff_make_location(path, line, col);
            if (loc != NULL && code >= FF_TRIM && code <= FF_SCRV && ff_loop.type != NULL) {
                /* positive references: (Loop, top), code 9-11 */
                PyObject *made = ff_make_loop(code, payload, loc);
                if (made == NULL) {
                    Py_DECREF(payload);
                    payload = NULL;
                }
                else if (made == Py_None)
                    Py_DECREF(made);
                else {
                    Py_DECREF(payload);
                    payload = made;
                    code += FF_MADE_LOOP - FF_TRIM;
                }
            }
            else if (loc != NULL && code == FF_PARM && ff_parm.type != NULL) {
                /* Parm(direction, array(values), location) */
                PyObject *vals[3], *parm;
                vals[0] = PyTuple_GET_ITEM(payload, 0);
                vals[1] = PyObject_CallOneArg(ff_array, PyTuple_GET_ITEM(payload, 1));
                vals[2] = loc;
                parm = vals[1] == NULL ? NULL : slot_new(&ff_parm, vals, 3);
                Py_XDECREF(vals[1]);
                Py_DECREF(payload);
                payload = parm;
            }
            else if (loc != NULL && (code == FF_CSTYPE || code == FF_DEG)) {
                PyObject *vals[3], *attr;
                vals[0] = code == FF_CSTYPE ? ff_cstype_kw : ff_deg_kw;
                vals[1] = payload;
                vals[2] = loc;
                attr = slot_new(&ff_attribute, vals, 3);
                Py_DECREF(payload);
                payload = attr;
            }
            if (loc == NULL || payload == NULL) {
                Py_XDECREF(loc);
                Py_XDECREF(payload);
                goto fail;
            }
            item = tuple_steal(5, PyLong_FromLong(code), PyLong_FromSsize_t(pos), LL(line),
                               loc, payload);
        }
        if (item == NULL || PyList_Append(items, item) < 0) {
            Py_XDECREF(item);
            goto fail;
        }
        Py_DECREF(item);
        pos = (e < end) ? (Py_ssize_t)(e - data) + 1 : len;
        line++;
        if (code == FF_END)
            break;
    }
    PyMem_Free(w);
    text_release(&tv);
    res = tuple_steal(3, items, PyLong_FromSsize_t(pos), LL(line));
    return res;
fail:
    text_release(&tv);
    PyMem_Free(w);
    Py_DECREF(items);
    return NULL;
}

/* ---- the crossing check of small polylines (wfbridge/geometry/crossings.py) ----
 * The same candidates (boxes grown by eps meet, pairs that are not neighbours) and the
 * same IEEE operations in the same order as its numpy form (_bucket_hits), one group
 * at a time: no contraction into fused multiply-adds. */

#define CR_LIMIT 1e75  /* coordinates and eps up to this: no product overflows */

#if defined(__clang__)
#define CR_NO_CONTRACT _Pragma("clang fp contract(off)")
#define CR_ATTR
#elif defined(__GNUC__)
#define CR_NO_CONTRACT
#define CR_ATTR __attribute__((optimize("fp-contract=off")))
#else
#define CR_NO_CONTRACT
#define CR_ATTR
#endif

static inline double
cr_min(double x, double y)
{
    return x < y ? x : y;
}

static inline double
cr_max(double x, double y)
{
    return x > y ? x : y;
}

/* the first crossing of one polyline's n segments a[i] -> b[i] ((n, 2) each), in
 * segment pair order: 1 and (*x, *y) when found */
static CR_ATTR int
cr_first(const double *a, const double *b, double e, Py_ssize_t n, int closed,
         double *lo, double *x, double *y)
{
    CR_NO_CONTRACT
    double *hi = lo + 2 * n, *d = lo + 4 * n;
    double tol = e * e;
    Py_ssize_t i, j;
    for (i = 0; i < n; i++) {
        lo[2 * i] = cr_min(a[2 * i], b[2 * i]) - e;
        hi[2 * i] = cr_max(a[2 * i], b[2 * i]) + e;
        lo[2 * i + 1] = cr_min(a[2 * i + 1], b[2 * i + 1]) - e;
        hi[2 * i + 1] = cr_max(a[2 * i + 1], b[2 * i + 1]) + e;
        d[2 * i] = b[2 * i] - a[2 * i];
        d[2 * i + 1] = b[2 * i + 1] - a[2 * i + 1];
    }
    for (i = 0; i < n; i++) {
        for (j = i + 2; j < n; j++) {
            double o1, o2, o3, o4;
            if (closed && i == 0 && j == n - 1)
                continue;
            if (!(lo[2 * j] <= hi[2 * i] && lo[2 * i] <= hi[2 * j] &&
                  lo[2 * j + 1] <= hi[2 * i + 1] && lo[2 * i + 1] <= hi[2 * j + 1]))
                continue;
            o1 = d[2 * i] * (a[2 * j + 1] - a[2 * i + 1]) -
                 d[2 * i + 1] * (a[2 * j] - a[2 * i]);
            o2 = d[2 * i] * (b[2 * j + 1] - a[2 * i + 1]) -
                 d[2 * i + 1] * (b[2 * j] - a[2 * i]);
            o3 = d[2 * j] * (a[2 * i + 1] - a[2 * j + 1]) -
                 d[2 * j + 1] * (a[2 * i] - a[2 * j]);
            o4 = d[2 * j] * (b[2 * i + 1] - a[2 * j + 1]) -
                 d[2 * j + 1] * (b[2 * i] - a[2 * j]);
            if (fabs(o1) <= tol && fabs(o2) <= tol && fabs(o3) <= tol && fabs(o4) <= tol)
                continue;  /* collinear */
            if (o1 * o2 <= tol && o3 * o4 <= tol) {
                double den = o1 - o2, t = den != 0.0 ? o1 / den : 0.0;
                double px = t * d[2 * j], py = t * d[2 * j + 1];
                *x = a[2 * j] + px;
                *y = a[2 * j + 1] + py;
                return 1;
            }
        }
    }
    return 0;
}

PyDoc_STRVAR(first_crossings_doc,
"first_crossings(a, b, eps, n, closed) -> list | None\n\n"
"The crossing check of polylines of n segments each: a and b the segments' starts\n"
"and ends (float64 buffers of (polylines, n, 2)), eps (float64, one per polyline).\n"
"Per polyline None or (x, y), the point of its first crossing in segment pair order\n"
"(as wfbridge.geometry.crossings._bucket_hits gives it); None when a value is not\n"
"finite or beyond 1e75 (the numpy form then checks them).");

static PyObject *
first_crossings(PyObject *mod, PyObject *args)
{
    PyObject *oa, *ob, *oe, *out = NULL;
    Py_buffer ba, bb, be;
    Py_ssize_t n, g, groups, k, total;
    int closed, ok = 1;
    double *work;
    if (!PyArg_ParseTuple(args, "OOOnp", &oa, &ob, &oe, &n, &closed))
        return NULL;
    if (n < 1) {
        PyErr_SetString(PyExc_ValueError, "first_crossings: n must be positive");
        return NULL;
    }
    if (PyObject_GetBuffer(oa, &ba, PyBUF_C_CONTIGUOUS) < 0)
        return NULL;
    if (PyObject_GetBuffer(ob, &bb, PyBUF_C_CONTIGUOUS) < 0) {
        PyBuffer_Release(&ba);
        return NULL;
    }
    if (PyObject_GetBuffer(oe, &be, PyBUF_C_CONTIGUOUS) < 0) {
        PyBuffer_Release(&ba);
        PyBuffer_Release(&bb);
        return NULL;
    }
    groups = be.len / (Py_ssize_t)sizeof(double);
    total = groups * n * 2;
    if (be.len % (Py_ssize_t)sizeof(double) || ba.len != total * (Py_ssize_t)sizeof(double) ||
        bb.len != ba.len) {
        PyErr_SetString(PyExc_ValueError, "first_crossings: sizes do not match");
        goto done;
    }
    {
        const double *a = (const double *)ba.buf, *b = (const double *)bb.buf;
        const double *e = (const double *)be.buf;
        for (k = 0; k < total && ok; k++)
            ok = fabs(a[k]) <= CR_LIMIT && fabs(b[k]) <= CR_LIMIT;
        for (k = 0; k < groups && ok; k++)
            ok = fabs(e[k]) <= CR_LIMIT;
        if (!ok) {
            Py_INCREF(Py_None);
            out = Py_None;
            goto done;
        }
        work = (double *)PyMem_Malloc((size_t)n * 6 * sizeof(double));
        out = PyList_New(groups);
        if (work == NULL || out == NULL) {
            PyMem_Free(work);
            Py_CLEAR(out);
            PyErr_NoMemory();
            goto done;
        }
        for (g = 0; g < groups; g++) {
            double x, y;
            PyObject *item;
            if (cr_first(a + g * n * 2, b + g * n * 2, e[g], n, closed, work, &x, &y))
                item = Py_BuildValue("(dd)", x, y);
            else {
                Py_INCREF(Py_None);
                item = Py_None;
            }
            if (item == NULL) {
                Py_CLEAR(out);
                break;
            }
            PyList_SET_ITEM(out, g, item);
        }
        PyMem_Free(work);
    }
done:
    PyBuffer_Release(&ba);
    PyBuffer_Release(&bb);
    PyBuffer_Release(&be);
    return out;
}

PyDoc_STRVAR(is_ascii_doc,
"is_ascii(data) -> bool\n\n"
"Whether every byte of data (bytes, or any object with a simple buffer: a memory\n"
"map) is below 0x80, so that its bytes are its characters (byte offsets are\n"
"character offsets and no decoding can fail).");

static PyObject *
is_ascii(PyObject *mod, PyObject *obj)
{
    Py_buffer b;
    const unsigned char *p, *e;
    uint64_t acc = 0;
    int ok = 1;
    if (PyObject_GetBuffer(obj, &b, PyBUF_SIMPLE) < 0)
        return NULL;
    p = (const unsigned char *)b.buf;
    e = p + b.len;
    Py_BEGIN_ALLOW_THREADS
    while (p < e && ((uintptr_t)p & 7u)) {
        acc |= *p++;
    }
    while (e - p >= 64 && !(acc & 0x80u)) {
        uint64_t w[8];
        memcpy(w, p, 64);
        acc |= w[0] | w[1] | w[2] | w[3] | w[4] | w[5] | w[6] | w[7];
        acc = (acc & 0x8080808080808080ull) ? 0x80u : 0;
        p += 64;
    }
    while (p < e)
        acc |= *p++;
    ok = !(acc & 0x80u);
    Py_END_ALLOW_THREADS
    PyBuffer_Release(&b);
    return PyBool_FromLong(ok);
}

static PyMethodDef module_methods[] = {
    {"is_ascii", is_ascii, METH_O, is_ascii_doc},
    {"format_vertices", format_vertices, METH_VARARGS, format_vertices_doc},
    {"format_polygons", format_polygons, METH_VARARGS, format_polygons_doc},
    {"ucs1", ucs1, METH_O, ucs1_doc},
    {"freeform_lines", freeform_lines, METH_VARARGS, freeform_lines_doc},
    {"register_classes", register_classes, METH_VARARGS, register_classes_doc},
    {"make_location", (PyCFunction)(void (*)(void))make_location, METH_FASTCALL,
     make_location_doc},
    {"first_crossings", first_crossings, METH_VARARGS, first_crossings_doc},
    {"parse_float", py_parse_float, METH_O,
     "parse_float(token: bytes) -> float or None (test hook: the reader's number parser)"},
    {"repr_float", py_repr_float, METH_O,
     "repr_float(x) -> str (test hook: the writer's number text)"},
    {"fast_repr", py_fast_repr, METH_O,
     "fast_repr(x) -> str or None (test hook: the writer's fast path alone)"},
    {NULL}
};

static struct PyModuleDef moduledef = {
    PyModuleDef_HEAD_INIT, "wfbridge._fastobj",
    "Native fast path of wfbridge's polygon reader and writer (see wfbridge.fastpath).",
    -1, module_methods,
};

PyMODINIT_FUNC
PyInit__fastobj(void)
{
    PyObject *m;
    if (PyType_Ready(&BlockType) < 0 || PyType_Ready(&ScannerType) < 0)
        return NULL;
#if WF_EXT_FP
    ext_check();
#endif
#ifdef WF_STRTOD_L
    if (!have_c_locale) {
        c_locale = WF_NEWLOCALE();
        have_c_locale = c_locale != (wf_locale)0;
    }
#endif
    m = PyModule_Create(&moduledef);
    if (m == NULL)
        return NULL;
    Py_INCREF(&ScannerType);
    if (PyModule_AddObject(m, "Scanner", (PyObject *)&ScannerType) < 0) {
        Py_DECREF(&ScannerType);
        Py_DECREF(m);
        return NULL;
    }
    if (PyModule_AddIntConstant(m, "EXTENDED_FP", WF_EXT_FP && ext_ok) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    if (PyModule_AddIntConstant(m, "EXACT_FP", WF_EXACT_FP) < 0) {
        Py_DECREF(m);
        return NULL;
    }
#ifdef WF_STRTOD_L
    if (PyModule_AddIntConstant(m, "STRTOD_L", have_c_locale) < 0) {
#else
    if (PyModule_AddIntConstant(m, "STRTOD_L", 0) < 0) {
#endif
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
