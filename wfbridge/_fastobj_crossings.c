/* _fastobj_crossings.c: first_crossings() of wfbridge._fastobj (see _fastobj.c). */
#include "_fastobj.h"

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

WF_DOCVAR(wf_first_crossings_doc,
"first_crossings(a, b, eps, n, closed) -> list | None\n\n"
"The crossing check of polylines of n segments each: a and b the segments' starts\n"
"and ends (float64 buffers of (polylines, n, 2)), eps (float64, one per polyline).\n"
"Per polyline None or (x, y), the point of its first crossing in segment pair order\n"
"(as wfbridge.geometry.crossings._bucket_hits gives it); None when a value is not\n"
"finite or beyond 1e75 (the numpy form then checks them).");

PyObject *
wf_first_crossings(PyObject *mod, PyObject *args)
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
