/* _fastobj_scanner.c: the Scanner type of wfbridge._fastobj (the scanning itself
 * is in _fastobj_scan.c) and the Block objects its buffers are handed over in.
 */
#include "_fastobj.h"

/* defaults of Scanner(seq_bytes=, par_bytes=) */
#define SEQ_BYTES ((Py_ssize_t)1 << 20)   /* parse this much alone before splitting */
#define PAR_BYTES ((Py_ssize_t)4 << 20)   /* split only when this much remains */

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
        wf_mem_free(self->p, self->cap, self->mapped);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static PyBufferProcs Block_as_buffer = {(getbufferproc)Block_getbuffer, NULL};

PyTypeObject wf_BlockType = {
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
    BlockObject *blk = PyObject_New(BlockObject, &wf_BlockType);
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
        wf_out_free(&self->out);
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
        wf_out_free(&self->out);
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
    if (wf_out_init(&self->out, 0) < 0) {
        wf_out_free(&self->out);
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
    if (wf_text_get(text, &tv) < 0)
        return NULL;
    c.text = tv.data;
    c.len = tv.len;
    if (pos < 0 || pos > c.len) {
        wf_text_release(&tv);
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
    rc = wf_scan_all(&self->out, &c, self->threads, pos, &line, &stop);
    Py_END_ALLOW_THREADS
    self->busy = 0;
    wf_text_release(&tv);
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
    if (wf_text_get(text, &tv) < 0)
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
    wf_text_release(&tv);
    return Py_BuildValue("(nL)", pos, lines);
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
    if (wf_get_buffer(rows, &r, VWIDTH[kind] * sizeof(double)) < 0)
        return NULL;
    if (wf_get_buffer(arity, &a, 1) < 0) {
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
    if (wf_get_buffer(co, &c, 3 * sizeof(int64_t)) < 0)
        return NULL;
    got = 1;
    if (wf_get_buffer(so, &s, sizeof(int64_t)) < 0)
        goto fail;
    got = 2;
    if (wf_get_buffer(sto, &st, sizeof(int32_t)) < 0)
        goto fail;
    got = 3;
    if (wf_get_buffer(lo, &l, sizeof(int64_t)) < 0)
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
    wf_out_free(o);
    if (wf_out_init(o, 0) < 0) {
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

PyTypeObject wf_ScannerType = {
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
