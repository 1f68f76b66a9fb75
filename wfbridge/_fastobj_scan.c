/* _fastobj_scan.c: the polygon reader's scanner (wfbridge._fastobj; see _fastobj.c).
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
 *
 * Here: the output buffers and events, the v/vt/vn/vp/f/l/p lines, the merge of a
 * second half and the split over two threads; the Scanner type is in
 * _fastobj_scanner.c.
 */
#include "_fastobj.h"

#define BIAS ((int64_t)1 << 61)
#define NEG_MARK (-((int64_t)1 << 60))

/* ------------------------------------------------------------------ output */

int
wf_out_init(Out *o, int relative)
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

void
wf_out_free(Out *o)
{
    int k;
    for (k = 0; k < 4; k++) {
        wf_buf_free(&o->vrow[k]);
        wf_buf_free(&o->varity[k]);
    }
    wf_buf_free(&o->vcolor);
    for (k = 0; k < 3; k++) {
        wf_buf_free(&o->corners[k]);
        wf_buf_free(&o->offsets[k]);
        wf_buf_free(&o->state[k]);
        wf_buf_free(&o->pline[k]);
    }
    wf_buf_free(&o->events);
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
int
wf_scan_all(Out *o, const ScanCtx *base, int threads, Py_ssize_t pos, int64_t *line,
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
    if (h == NULL || wf_out_init(&h->out, 1) < 0) {
        if (h) {
            wf_out_free(&h->out);
            free(h);
        }
        return scan_range(o, &c0, b, len, line, stop);
    }
    h->ctx = *base;
    h->ctx.abort_flag = &abort_flag;
    h->pos = mid;
    h->end = len;
    h->line = 1;
    if (!wf_job_start(&job, half_run, h)) {
        wf_out_free(&h->out);
        free(h);
        return scan_range(o, &c0, b, len, line, stop);
    }
    base->stats->splits++;
    rc0 = scan_range(o, &c0, b, mid, line, stop);
    if (rc0 != SCAN_END)
        abort_flag = 1;
    wf_job_join(&job);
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
    wf_out_free(&h->out);
    free(h);
    return rc;
}
