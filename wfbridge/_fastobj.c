/* _fastobj.c: wfbridge._fastobj, the native fast path of wfbridge's polygon reader
 * and writer: the module's functions and its initialisation.
 *
 * Python C API only (no numpy C API): buffers are plain malloc'd memory that
 * `Scanner.take()` hands to Python as writable buffer objects, which
 * wfbridge.reader.scan wraps with np.frombuffer (no copy).
 *
 * The units (sources in setup.py; shared declarations in _fastobj.h):
 *   _fastobj.c            this one: the method table and the module's init
 *   _fastobj_common.c     the number parser's state, buffers, threads, text views,
 *                         ucs1(), is_ascii(), parse_float() (the parser: _fastobj.h)
 *   _fastobj_scan.c       the scanner: v/vt/vn/vp/f/l/p lines, two threads, merging
 *   _fastobj_scanner.c    the Scanner and Block types
 *   _fastobj_format.c     format_vertices(), format_polygons(), repr_float(), fast_repr()
 *   _fastobj_freeform.c   freeform_lines(), register_classes(), make_location()
 *   _fastobj_crossings.c  first_crossings()
 */
#include "_fastobj.h"

static PyMethodDef module_methods[] = {
    {"is_ascii", wf_is_ascii, METH_O, wf_is_ascii_doc},
    {"format_vertices", wf_format_vertices, METH_VARARGS, wf_format_vertices_doc},
    {"format_polygons", wf_format_polygons, METH_VARARGS, wf_format_polygons_doc},
    {"ucs1", wf_ucs1, METH_O, wf_ucs1_doc},
    {"freeform_lines", wf_freeform_lines, METH_VARARGS, wf_freeform_lines_doc},
    {"register_classes", wf_register_classes, METH_VARARGS, wf_register_classes_doc},
    {"make_location", (PyCFunction)(void (*)(void))wf_make_location, METH_FASTCALL,
     wf_make_location_doc},
    {"first_crossings", wf_first_crossings, METH_VARARGS, wf_first_crossings_doc},
    {"parse_float", wf_py_parse_float, METH_O,
     "parse_float(token: bytes) -> float or None (test hook: the reader's number parser)"},
    {"repr_float", wf_py_repr_float, METH_O,
     "repr_float(x) -> str (test hook: the writer's number text)"},
    {"fast_repr", wf_py_fast_repr, METH_O,
     "fast_repr(x) -> str or None (test hook: the writer's fast path alone)"},
    {NULL}
};

static struct PyModuleDef moduledef = {
    PyModuleDef_HEAD_INIT, "wfbridge._fastobj",
    "Native fast path of wfbridge's polygon reader and writer (see wfbridge.reader.scan).",
    -1, module_methods,
};

PyMODINIT_FUNC
PyInit__fastobj(void)
{
    PyObject *m;
    if (PyType_Ready(&wf_BlockType) < 0 || PyType_Ready(&wf_ScannerType) < 0)
        return NULL;
#if WF_EXT_FP
    wf_ext_check();
#endif
#ifdef WF_STRTOD_L
    if (!wf_have_c_locale) {
        wf_c_locale = WF_NEWLOCALE();
        wf_have_c_locale = wf_c_locale != (wf_locale)0;
    }
#endif
    m = PyModule_Create(&moduledef);
    if (m == NULL)
        return NULL;
    Py_INCREF(&wf_ScannerType);
    if (PyModule_AddObject(m, "Scanner", (PyObject *)&wf_ScannerType) < 0) {
        Py_DECREF(&wf_ScannerType);
        Py_DECREF(m);
        return NULL;
    }
    if (PyModule_AddIntConstant(m, "EXTENDED_FP", WF_EXT_FP && wf_ext_ok) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    if (PyModule_AddIntConstant(m, "EXACT_FP", WF_EXACT_FP) < 0) {
        Py_DECREF(m);
        return NULL;
    }
#ifdef WF_STRTOD_L
    if (PyModule_AddIntConstant(m, "STRTOD_L", wf_have_c_locale) < 0) {
#else
    if (PyModule_AddIntConstant(m, "STRTOD_L", 0) < 0) {
#endif
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
