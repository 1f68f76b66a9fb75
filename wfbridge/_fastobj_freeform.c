/* _fastobj_freeform.c: the free-form line tokeniser of wfbridge._fastobj (see
 * _fastobj.c).
 *
 * `freeform_lines()` tokenises the plain free-form body lines (parm, trim/hole/scrv,
 * end, curv2, surf) that the reader's quick lane reads (wfbridge/reader/quick.py,
 * whose pure-Python code reads the same lines to the same items without it).
 */
#include "_fastobj.h"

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

WF_DOCVAR(wf_register_classes_doc,
"register_classes(Location, Attribute, Parm=None, array=None, Loop=None,\n"
"                 Piece=None)\n\n"
"The classes freeform_lines() makes when it is given a path: wfbridge.diagnostics.\n"
"Location (path, line, col, element) and wfbridge.model.Attribute (keyword, values,\n"
"location), and with Parm and array (numpy.array) wfbridge.model.Parm (direction,\n"
"values, location; values = array(the numbers)), with Loop and Piece wfbridge.model.\n"
"Loop (kind, pieces, location) and Piece (u0, u1, curve): dataclasses whose slots are\n"
"exactly those fields.");

PyObject *
wf_register_classes(PyObject *mod, PyObject *args)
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

WF_DOCVAR(wf_make_location_doc,
"make_location(path, line, col) -> Location\n\n"
"Location(path, line, col) as freeform_lines() makes it (after register_classes).");

PyObject *
wf_make_location(PyObject *mod, PyObject *const *args, Py_ssize_t nargs)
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

WF_DOCVAR(wf_freeform_lines_doc,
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

PyObject *
wf_freeform_lines(PyObject *mod, PyObject *args)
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
    if (wf_text_get(obj, &tv) < 0)
        return NULL;
    data = tv.data;
    len = tv.len;
    if (stop < len)
        len = stop < 0 ? 0 : stop;
    if (pos < 0 || pos > len) {
        wf_text_release(&tv);
        PyErr_SetString(PyExc_ValueError, "pos outside the text");
        return NULL;
    }
    w = (Words *)PyMem_Malloc(sizeof(Words));
    items = PyList_New(0);
    if (w == NULL || items == NULL) {
        wf_text_release(&tv);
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
    wf_text_release(&tv);
    res = tuple_steal(3, items, PyLong_FromSsize_t(pos), LL(line));
    return res;
fail:
    wf_text_release(&tv);
    PyMem_Free(w);
    Py_DECREF(items);
    return NULL;
}
