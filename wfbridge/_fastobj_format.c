/* _fastobj_format.c: the writer's fast path in wfbridge._fastobj (see _fastobj.c).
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
#include "_fastobj.h"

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

WF_DOCVAR(wf_format_vertices_doc,
"format_vertices(prefix, values, width, arity, color, is_v, threads=1) -> str\n\n"
"The lines prefix + numbers + newline of vertex rows (float64, `width` per row),\n"
"each with the numbers its arity says, as wfbridge's writer writes them.");

PyObject *
wf_format_vertices(PyObject *mod, PyObject *args)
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
    if (wf_get_buffer(vo, &vb, (size_t)width * sizeof(double)) < 0)
        return NULL;
    if (wf_get_buffer(ao, &ab, 1) < 0) {
        PyBuffer_Release(&vb);
        return NULL;
    }
    n = ab.len;
    if (vb.len != n * width * (Py_ssize_t)sizeof(double)) {
        PyErr_SetString(PyExc_ValueError, "values and arity differ in length");
        goto done;
    }
    if (co != Py_None) {
        if (wf_get_buffer(co, &cb, 3 * sizeof(double)) < 0)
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
    if (nparts == 2 && wf_job_start(&job, vpart_run, &parts[1])) {
        vpart_run(&parts[0]);
        wf_job_join(&job);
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
        wf_buf_free(&parts[k].out);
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

WF_DOCVAR(wf_format_polygons_doc,
"format_polygons(prefix, corners, offsets, threads=1) -> str\n\n"
"The lines of elements k = 0..len(offsets)-2: prefix, corners\n"
"offsets[k]..offsets[k+1] as v, v/vt, v//vn or v/vt/vn (1-based), newline.");

PyObject *
wf_format_polygons(PyObject *mod, PyObject *args)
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
    if (wf_get_buffer(co, &cb, 3 * sizeof(int64_t)) < 0)
        return NULL;
    if (wf_get_buffer(oo, &ob, sizeof(int64_t)) < 0) {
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
    if (nparts == 2 && wf_job_start(&job, ppart_run, &parts[1])) {
        ppart_run(&parts[0]);
        wf_job_join(&job);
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
        wf_buf_free(&parts[k].out);
    PyBuffer_Release(&cb);
    PyBuffer_Release(&ob);
    return res;
}

PyObject *
wf_py_repr_float(PyObject *mod, PyObject *arg)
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

PyObject *
wf_py_fast_repr(PyObject *mod, PyObject *arg)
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
