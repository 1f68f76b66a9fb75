/* _fastobj_common.c: the helpers the units of wfbridge._fastobj share (see
 * _fastobj.h): the number parser's state (the extended-precision check, the "C"
 * locale), buffers, threads and text views; and the text functions ucs1() and
 * is_ascii() and the number parser's test hook parse_float().
 */
#include "_fastobj.h"

#ifdef WF_STRTOD_L
wf_locale wf_c_locale;
int wf_have_c_locale = 0;
#endif

#if WF_EXT_FP
int wf_ext_ok = 0;

/* whether long double operations round to 64 bits (set once, at import) */
void
wf_ext_check(void)
{
    volatile long double one = 1.0L, tiny = 0x1p-63L, x;
    volatile long double a = 9007199254740993.0L, b = 3.0L, q;  /* (2^53 + 1) / 3 */
    x = one + tiny;
    q = a * b;
    wf_ext_ok = x != one && q == 27021597764222979.0L && P10L[27] == 1e27L &&
                (uint64_t)(P10L[27] / 1e8L) == 10000000000000000000ULL;
}
#endif

/* ------------------------------------------------------------------ buffers */

#define MAP_BYTES ((size_t)1 << 20)
#define POP_BYTES ((size_t)2 << 20)

#ifdef WF_MAP
static int populate_ok = 1;
#endif

int
wf_buf_grow_slow(Buf *b, size_t want)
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
        return wf_buf_grow_slow(b, want);             /* populate */
    }
#endif
    p = (char *)realloc(b->p, cap);
    if (p == NULL)
        return -1;
    b->p = p;
    b->cap = b->lim = cap;
    return 0;
}

void
wf_mem_free(char *p, size_t cap, int mapped)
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

void
wf_buf_free(Buf *b)
{
    if (b->p)
        wf_mem_free(b->p, b->cap, b->mapped);
    b->p = NULL;
    b->n = b->cap = b->lim = 0;
    b->mapped = 0;
}

/* ------------------------------------------------------------------ threads */

static void
job_main(void *p)
{
    Job *j = (Job *)p;
    j->fn(j->arg);
    PyThread_release_lock(j->done);
}

/* start fn(arg) on a new thread; returns 0 if it could not (run it yourself) */
int
wf_job_start(Job *j, void (*fn)(void *), void *arg)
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

void
wf_job_join(Job *j)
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

/* ------------------------------------------------------------------ Python objects */

int
wf_text_get(PyObject *obj, TextView *tv)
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

void
wf_text_release(TextView *tv)
{
    if (tv->held) {
        PyBuffer_Release(&tv->buf);
        tv->held = 0;
    }
}

int
wf_get_buffer(PyObject *obj, Py_buffer *view, size_t itemsize)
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

/* ------------------------------------------------------------------ helpers */

WF_DOCVAR(wf_ucs1_doc,
"ucs1(text) -> str or bytes\n\n"
"text itself when it is stored one byte per character (Latin-1), else bytes\n"
"of the same length with every character above U+00FF replaced by 0x01\n"
"(which no fast-path token accepts, so such lines go to the general reader).");

PyObject *
wf_ucs1(PyObject *mod, PyObject *text)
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

PyObject *
wf_py_parse_float(PyObject *mod, PyObject *arg)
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

WF_DOCVAR(wf_is_ascii_doc,
"is_ascii(data) -> bool\n\n"
"Whether every byte of data (bytes, or any object with a simple buffer: a memory\n"
"map) is below 0x80, so that its bytes are its characters (byte offsets are\n"
"character offsets and no decoding can fail).");

PyObject *
wf_is_ascii(PyObject *mod, PyObject *obj)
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

