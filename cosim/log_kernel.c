/* The MCAP logger's compiled helpers (cosim/mcap_file.py, cosim/mcap_layout.py), loaded by
 * cosim/native.py through ctypes like the step kernel (built when golfsim is installed, setup.py:
 * the extension golfsim.cosim._log_kernel, LK_SOURCE_SHA256 the digest of this file). Each has a
 * Python reference of the same result (the fallback without a compiler; tests/cosim/test_log_kernel.py
 * compares them):
 *
 *   lk_gather       n byte segments (address, length) copied one after the other: a chunk's Message
 *                   records in log-time order from the streams' buffers, without a Python object per
 *                   message (BulkWriter.add_streams);
 *   lk_compose      messages of a fixed layout (a Foxglove SceneUpdate's entities, a FrameTransforms
 *                   batch): per item a length-delimited field of the message's head and the item's
 *                   template with the sample's doubles written in (mcap_layout.Composer);
 *   lk_quaternions  rotation matrices (parent <- child) as unit quaternions (x, y, z, w), w >= 0, by
 *                   Shepperd's method with numpy's reference's operations in its order
 *                   (mcap_layout.rotation_to_quaternion), so both give the same doubles;
 *   the Foxglove scene and /tf (foxglove_scene.py, mcap_log.py's /tf methods):
 *   lk_select       the first sample at or after the next instant, then one per interval (the scene's
 *                   and /tf's rates; mcap_layout.select_reference); lk_select_sorted the trail's (its
 *                   searchsorted steps, numpy's bisection);
 *   lk_values       value programs: a sample row's doubles for the scene's entities and /tf's frames
 *                   (copies, a rotation's quaternion, an arrow's quaternion and lengths; the numpy
 *                   references' operations in their order);
 *   lk_compose_stamped, lk_compose_rows, lk_scene_batch
 *                   lk_compose with the heads written here (timestamp, and the entity metadata
 *                   sim_time_s = repr of the sample time by the interpreter's own float repr);
 *   lk_trail        the trail's messages from the points' records so far;
 *   lk_tf_merge     /tf's FrameTransforms batches, the components' instants merged.
 */
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#ifdef _WIN32
#define EXPORT __declspec(dllexport)
#else
#define EXPORT __attribute__((visibility("default")))
#endif

#ifndef LK_SOURCE_SHA256
#define LK_SOURCE_SHA256 ""
#endif

EXPORT const char *lk_source_sha256(void) { return LK_SOURCE_SHA256; }

/* Copy segment i (addr[i], len[i] bytes) to dst, one after the other; returns the bytes copied. */
EXPORT uint64_t lk_gather(uint8_t *dst, uint64_t n, const uint64_t *addr, const uint64_t *len) {
    uint64_t pos = 0;
    for (uint64_t i = 0; i < n; i++) {
        if (len[i]) {
            memcpy(dst + pos, (const void *)(uintptr_t)addr[i], (size_t)len[i]);
            pos += len[i];
        }
    }
    return pos;
}

/* numpy's np.nan_to_num(v, nan=-inf): NaN -> -inf, +-inf -> +-DBL_MAX (the formula's choice) */
static double choice_key(double v) {
    if (isnan(v)) return -INFINITY;
    if (isinf(v)) return v > 0 ? DBL_MAX : -DBL_MAX;
    return v;
}

/* numpy's np.maximum(a, 0.0): a NaN stays NaN */
static double at_least_0(double a) { return (a >= 0.0 || isnan(a)) ? a : 0.0; }

/* One rotation matrix m (row-major 3 x 3) -> o = (x, y, z, w). The reference (numpy): diag = (m00 +
 * m11 + m22, m00, m11, m22); the first largest of them chooses the formula (np.nan_to_num(d,
 * nan=-inf)); s = sqrt(np.maximum(1 + d, 0)) * 2; the components as written there, then divided by
 * their norm sqrt(((x*x + y*y) + z*z) + w*w); w < 0 flips the sign of all four. */
static void quaternion(const double *m, double *o) {
    double m00 = m[0], m01 = m[1], m02 = m[2], m10 = m[3], m11 = m[4], m12 = m[5];
    double m20 = m[6], m21 = m[7], m22 = m[8];
    double d[4] = {m00 + m11 + m22, m00, m11, m22};
    int c = 0;
    double best = choice_key(d[0]);
    for (int j = 1; j < 4; j++) {
        double v = choice_key(d[j]);
        if (v > best) {
            best = v;
            c = j;
        }
    }
    double x, y, z, w, s;
    if (c == 0) {
        double a = 1.0 + d[0];
        s = sqrt(at_least_0(a)) * 2.0;
        x = (m21 - m12) / s; y = (m02 - m20) / s; z = (m10 - m01) / s; w = 0.25 * s;
    } else if (c == 1) {
        double a = 1.0 + m00 - m11 - m22;
        s = sqrt(at_least_0(a)) * 2.0;
        x = 0.25 * s; y = (m01 + m10) / s; z = (m02 + m20) / s; w = (m21 - m12) / s;
    } else if (c == 2) {
        double a = 1.0 + m11 - m00 - m22;
        s = sqrt(at_least_0(a)) * 2.0;
        x = (m01 + m10) / s; y = 0.25 * s; z = (m12 + m21) / s; w = (m02 - m20) / s;
    } else {
        double a = 1.0 + m22 - m00 - m11;
        s = sqrt(at_least_0(a)) * 2.0;
        x = (m02 + m20) / s; y = (m12 + m21) / s; z = 0.25 * s; w = (m10 - m01) / s;
    }
    double norm = sqrt(((x * x + y * y) + z * z) + w * w);
    x /= norm; y /= norm; z /= norm; w /= norm;
    if (w < 0.0) {
        x = -x; y = -y; z = -z; w = -w;
    }
    o[0] = x; o[1] = y; o[2] = z; o[3] = w;
}

/* Row i of R: 9 doubles at R + i * stride (row-major 3 x 3) -> q[4 i .. 4 i + 3] = (x, y, z, w). */
EXPORT void lk_quaternions(const double *R, uint64_t n, uint64_t stride, double *q) {
    for (uint64_t i = 0; i < n; i++)
        quaternion(R + i * stride, q + 4 * i);
}

static uint8_t *put_varint(uint8_t *o, uint64_t v) {
    while (v >= 0x80) {
        *o++ = (uint8_t)(v | 0x80);
        v >>= 7;
    }
    *o++ = (uint8_t)v;
    return o;
}

/* One message's items (lk_compose, lk_compose_rows): for every item e, the length-delimited field `tag`
 * holding the head (lh bytes) and then item e's template with the doubles v[j], j in val_off[e] ..
 * val_off[e + 1], written at the template's positions dpos[j] (absolute in tpl); returns the end. */
static uint8_t *put_items(uint8_t *o, const uint8_t *head, uint64_t lh, const double *v, uint64_t n_items,
                          uint64_t tag, const uint8_t *tpl, const int64_t *tpl_off, const int64_t *dpos,
                          const int64_t *val_off) {
    for (uint64_t e = 0; e < n_items; e++) {
        int64_t t0 = tpl_off[e], t1 = tpl_off[e + 1];
        *o++ = (uint8_t)tag;
        o = put_varint(o, lh + (uint64_t)(t1 - t0));
        memcpy(o, head, lh);
        o += lh;
        memcpy(o, tpl + t0, (size_t)(t1 - t0));
        for (int64_t j = val_off[e]; j < val_off[e + 1]; j++)
            memcpy(o + (dpos[j] - t0), v + j, 8);
        o += t1 - t0;
    }
    return o;
}

/* n messages of a fixed layout (mcap_layout.Composer): message i is, for every item e in turn, the
 * length-delimited field `tag` holding head i (heads + head_off[i], head_len[i] bytes) and then item
 * e's template (tpl + tpl_off[e] .. tpl_off[e + 1]) with the doubles vals[i * nv + j], j in
 * val_off[e] .. val_off[e + 1], written at the template's positions dpos[j] (absolute in tpl). Message i goes to out + out_off[i] (out_off[n]: the end); returns the bytes written. */
EXPORT uint64_t lk_compose(uint64_t n, const uint8_t *heads, const int64_t *head_off, const int64_t *head_len,
                           const double *vals, uint64_t nv, uint64_t n_items, uint64_t tag, const uint8_t *tpl,
                           const int64_t *tpl_off, const int64_t *dpos, const int64_t *val_off,
                           uint8_t *out, int64_t *out_off) {
    uint8_t *o = out;
    for (uint64_t i = 0; i < n; i++) {
        out_off[i] = (int64_t)(o - out);
        const uint8_t *h = heads + head_off[i];
        uint64_t lh = (uint64_t)head_len[i];
        o = put_items(o, h, lh, vals + i * nv, n_items, tag, tpl, tpl_off, dpos, val_off);
    }
    out_off[n] = (int64_t)(o - out);
    return (uint64_t)(o - out);
}

/* ---- the Foxglove scene's and /tf's messages (cosim/foxglove_scene.py, cosim/mcap_log.py) ---- */

/* Rows i of t (t[i * stride], in order) at or after the next instant: t >= *next - eps selects row i
 * and moves the instant to t + iv (the references: the loops of FoxgloveSceneWriter.encode, eps = 0,
 * and McapLogger._tf_rows, eps = 1e-9; mcap_layout.select_reference). The selected rows go to out;
 * *next is the instant after them; returns their count. */
EXPORT uint64_t lk_select(const double *t, uint64_t n, int64_t stride, double *next, double iv, double eps,
                          int64_t *out) {
    double nxt = *next;
    uint64_t m = 0;
    for (uint64_t i = 0; i < n; i++) {
        double ti = t[(int64_t)i * stride];
        if (ti >= nxt - eps) {
            out[m++] = (int64_t)i;
            nxt = ti + iv;
        }
    }
    *next = nxt;
    return m;
}

/* numpy's order of doubles for sorting and searchsorted: a < b, NaN after everything */
static int np_less(double a, double b) { return a < b || (b != b && a == a); }

/* np.searchsorted(t, v, side="left") for one key: numpy's bisection (npysort/binsearch.cpp) step for step */
static uint64_t np_left(const double *t, uint64_t n, int64_t stride, double v) {
    uint64_t lo = 0, hi = n;
    while (lo < hi) {
        uint64_t mid = lo + ((hi - lo) >> 1);
        if (np_less(t[(int64_t)mid * stride], v))
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo;
}

/* The trail's rows (the reference: _TrailState.encode): i = searchsorted(t, *next); while i < n: row
 * i, *next = t[i] + iv, i = max(i + 1, searchsorted(t, *next)). Returns the rows' count. */
EXPORT uint64_t lk_select_sorted(const double *t, uint64_t n, int64_t stride, double *next, double iv,
                                 int64_t *out) {
    uint64_t m = 0, i = np_left(t, n, stride, *next);
    while (i < n) {
        out[m++] = (int64_t)i;
        *next = t[(int64_t)i * stride] + iv;
        uint64_t j = np_left(t, n, stride, *next);
        i = j > i + 1 ? j : i + 1;
    }
    return m;
}

/* google.protobuf.Timestamp of ns >= 0 as the length-delimited field `tag` (mcap_layout._timestamp_field):
 * tag, length, 0x08 seconds (if not 0), 0x10 nanoseconds (if not 0) */
static uint8_t *put_stamp(uint8_t *o, uint64_t ns, uint8_t tag) {
    uint8_t body[24], *b = body;
    uint64_t sec = ns / 1000000000u, nanos = ns % 1000000000u;
    if (sec) {
        *b++ = 0x08;
        b = put_varint(b, sec);
    }
    if (nanos) {
        *b++ = 0x10;
        b = put_varint(b, nanos);
    }
    *o++ = tag;
    o = put_varint(o, (uint64_t)(b - body));
    memcpy(o, body, (size_t)(b - body));
    return o + (b - body);
}

/* SceneEntity field 6, the KeyValuePair sim_time_s = text (foxglove_scene._metadata_field) */
static uint8_t *put_sim_time(uint8_t *o, const uint8_t *text, uint64_t len) {
    static const uint8_t key[] = {0x0a, 0x0a, 's', 'i', 'm', '_', 't', 'i', 'm', 'e', '_', 's', 0x12};
    *o++ = 0x32;
    o = put_varint(o, len + 14);
    memcpy(o, key, sizeof key);
    o += sizeof key;
    o = put_varint(o, len);
    memcpy(o, text, (size_t)len);
    return o + len;
}

/* Python's repr of a double, by the interpreter's own function (float_repr: PyOS_double_to_string(t,
 * 'r', 0, Py_DTSF_ADD_DOT_0, NULL), the string freed by PyMem_Free), whose addresses the caller passes
 * (cosim/native.py, from ctypes.pythonapi), called with the GIL held (ctypes.PYFUNCTYPE). */
typedef char *(*double_to_string_fn)(double, char, int, int, int *);
typedef void (*mem_free_fn)(void *);
#define PY_DTSF_ADD_DOT_0 0x02

/* The texts made so far, by the double's bits (direct-mapped, 4096 slots: a session's drives share
 * their sample times): a hit is the interpreter's text for exactly these bits, so the same bytes. Read
 * and written with the GIL held (the helpers that use it are called through ctypes.PYFUNCTYPE). */
#define REPR_SLOTS 4096
static struct {
    uint64_t bits;
    uint8_t len;                      /* 0: empty */
    char text[31];
} repr_cache[REPR_SLOTS];

/* the metadata field sim_time_s = repr(t); NULL when the interpreter's function fails (no memory) or
 * the text is longer than 64 bytes */
static uint8_t *put_sim_time_repr(uint8_t *o, double t, const void *to_string, const void *mem_free) {
    uint64_t bits;
    memcpy(&bits, &t, 8);
    uint64_t h = bits * 0x9E3779B97F4A7C15u;
    unsigned slot = (unsigned)(h >> 52) & (REPR_SLOTS - 1);
    if (repr_cache[slot].len && repr_cache[slot].bits == bits)
        return put_sim_time(o, (const uint8_t *)repr_cache[slot].text, repr_cache[slot].len);
    char *text = ((double_to_string_fn)to_string)(t, 'r', 0, PY_DTSF_ADD_DOT_0, NULL);
    if (!text)
        return NULL;
    size_t len = strlen(text);
    if (len <= 64)
        o = put_sim_time(o, (const uint8_t *)text, len);
    if (len > 0 && len <= sizeof repr_cache[slot].text) {
        repr_cache[slot].bits = bits;
        repr_cache[slot].len = (uint8_t)len;
        memcpy(repr_cache[slot].text, text, len);
    }
    ((mem_free_fn)mem_free)(text);
    return len <= 64 ? o : NULL;
}

/* The metadata field sim_time_s = repr(t) of each of n doubles (tests/cosim/test_log_kernel.py: against
 * foxglove_scene._metadata_field), written one after the other; off[i]: where field i starts, off[n] the
 * end. Returns the bytes written, or UINT64_MAX (no memory, or more than cap). */
EXPORT uint64_t lk_sim_time_fields(uint64_t n, const double *t, uint8_t *out, uint64_t cap, int64_t *off,
                                   const void *to_string, const void *mem_free) {
    uint8_t *o = out;
    for (uint64_t i = 0; i < n; i++) {
        if ((uint64_t)(o - out) + 80 > cap)
            return UINT64_MAX;
        off[i] = (int64_t)(o - out);
        o = put_sim_time_repr(o, t[i], to_string, mem_free);
        if (!o)
            return UINT64_MAX;
    }
    off[n] = (int64_t)(o - out);
    return (uint64_t)(o - out);
}

/* The next of the texts separated by single spaces: its start *at, its length; *at moves past it. */
static uint64_t next_text(const uint8_t *text, uint64_t text_len, uint64_t *at) {
    uint64_t a = *at, e = a;
    while (e < text_len && text[e] != ' ')
        e++;
    *at = e + 1;
    return e - a;
}

/* The next of the space-separated sim_time_s texts (at most 64 bytes) as the field put_sim_time writes;
 * NULL when the texts have run out or one is too long. */
static uint8_t *put_next_sim_time(uint8_t *o, const uint8_t *text, uint64_t text_len, uint64_t *at) {
    if (*at > text_len)
        return NULL;
    uint64_t start = *at, len = next_text(text, text_len, at);
    if (len > 64)
        return NULL;
    return put_sim_time(o, text + start, len);
}

/* The value programs' operations (mcap_layout.ValueProgram): each writes the next doubles of a row */
enum { OP_COPY = 0,      /* col: the row's value in column col */
       OP_QUAT = 1,      /* c0..c8: the quaternion (x, y, z, w) of the rotation matrix in those columns */
       OP_ARROW = 2,     /* c0 c1 c2 k: the quaternion rotating +x onto the vector v in columns c0..c2
                            (foxglove_scene._x_to), then 0.8 L and 0.2 L, L = |v| * consts[k] */
       OP_CONST = 3 };   /* k: consts[k] */

/* foxglove_scene._x_to for one vector, numpy's operations in their order: length = sqrt((a a + b b) +
 * c c), u = v / length, q = (0, -u2, u1, 1 + u0) / |q| (|q| not > 1e-9: (0, 0, 1, 0)), length 0: the
 * identity */
static double arrow(double a, double b, double c, double *q) {
    double length = sqrt((a * a + b * b) + c * c);
    double u0 = a / length, u1 = b / length, u2 = c / length;
    double q1 = -u2, q2 = u1, q3 = 1.0 + u0;
    double norm = sqrt(((0.0 * 0.0 + q1 * q1) + q2 * q2) + q3 * q3);
    if (!(norm > 1e-9)) {
        q[0] = 0.0; q[1] = 0.0; q[2] = 1.0; q[3] = 0.0;
    } else {
        q[0] = 0.0 / norm; q[1] = q1 / norm; q[2] = q2 / norm; q[3] = q3 / norm;
    }
    if (length == 0.0) {
        q[0] = 0.0; q[1] = 0.0; q[2] = 0.0; q[3] = 1.0;
    }
    return length;
}

/* One row through the program (prog[0 .. n_prog), operations above) into o .. end: the doubles
 * written, or -1 for an unknown operation or more than end - o */
static int64_t run_program(const double *row, const int64_t *prog, uint64_t n_prog, const double *consts,
                           double *o, const double *end) {
    double *o0 = o;
    uint64_t p = 0;
    while (p < n_prog) {
        int64_t op = prog[p];
        if (op == OP_COPY) {
            if (o + 1 > end) return -1;
            *o++ = row[prog[p + 1]];
            p += 2;
        } else if (op == OP_QUAT) {
            double R[9];
            if (o + 4 > end) return -1;
            for (int j = 0; j < 9; j++)
                R[j] = row[prog[p + 1 + j]];
            quaternion(R, o);
            o += 4;
            p += 10;
        } else if (op == OP_ARROW) {
            if (o + 6 > end) return -1;
            double L = arrow(row[prog[p + 1]], row[prog[p + 2]], row[prog[p + 3]], o) * consts[prog[p + 4]];
            o[4] = 0.8 * L;
            o[5] = 0.2 * L;
            o += 6;
            p += 5;
        } else if (op == OP_CONST) {
            if (o + 1 > end) return -1;
            *o++ = consts[prog[p + 1]];
            p += 2;
        } else {
            return -1;
        }
    }
    return (int64_t)(o - o0);
}

/* Rows rows[i] (NULL: row i) of block (row r at block + r * row_stride doubles) through the program
 * into out (m rows of nv doubles). Returns the doubles written per row (the caller checks it is nv),
 * or UINT64_MAX for an unknown operation or more than nv. */
EXPORT uint64_t lk_values(const double *block, uint64_t m, int64_t row_stride, const int64_t *rows,
                          const int64_t *prog, uint64_t n_prog, const double *consts, double *out, uint64_t nv) {
    int64_t per_row = 0;
    for (uint64_t i = 0; i < m; i++) {
        const double *row = block + (rows ? rows[i] : (int64_t)i) * row_stride;
        per_row = run_program(row, prog, n_prog, consts, out + i * nv, out + (i + 1) * nv);
        if (per_row < 0)
            return UINT64_MAX;
    }
    return (uint64_t)per_row;
}

EXPORT uint64_t lk_compose_rows(uint64_t n, const int64_t *lt, uint64_t stamp_tag, const uint8_t *text,
                                uint64_t text_len, const double *vals, uint64_t nv, int64_t row_stride,
                                const int64_t *rows, const int64_t *prog, uint64_t n_prog, const double *consts,
                                uint64_t n_items, uint64_t tag, const uint8_t *tpl, const int64_t *tpl_off,
                                const int64_t *dpos, const int64_t *val_off, uint8_t *out, uint64_t cap,
                                int64_t *out_off, double *scratch, const void *to_string, const void *mem_free);

/* lk_compose with the heads made here: head i = the timestamp field (stamp_tag) of lt[i] and, with a
 * text (the sim_time_s texts of the messages separated by single spaces), the metadata field of text i
 * (a Foxglove SceneUpdate's entities; without text a FrameTransforms batch). Writes at most cap bytes:
 * returns the bytes written, or UINT64_MAX when they would not fit or the texts are too few. */
EXPORT uint64_t lk_compose_stamped(uint64_t n, const int64_t *lt, uint64_t stamp_tag, const uint8_t *text,
                                   uint64_t text_len, const double *vals, uint64_t nv, uint64_t n_items,
                                   uint64_t tag, const uint8_t *tpl, const int64_t *tpl_off, const int64_t *dpos,
                                   const int64_t *val_off, uint8_t *out, uint64_t cap, int64_t *out_off) {
    return lk_compose_rows(n, lt, stamp_tag, text, text_len, vals, nv, 0, NULL, NULL, 0, NULL, n_items, tag, tpl,
                           tpl_off, dpos, val_off, out, cap, out_off, NULL, NULL, NULL);
}

/* lk_compose_stamped, and with prog not NULL: vals is a block of sample rows (row stride row_stride
 * doubles) and message i's nv values are made by the value program (prog, n_prog, consts; see lk_values)
 * from row rows[i] (NULL: i), in scratch (nv doubles); its log time is lt[that row]; without a text and
 * with to_string (the interpreter's PyOS_double_to_string, see put_sim_time_repr; the GIL held), its
 * sim_time_s is repr of the row's column 0 (the sample's time). */
EXPORT uint64_t lk_compose_rows(uint64_t n, const int64_t *lt, uint64_t stamp_tag, const uint8_t *text,
                                uint64_t text_len, const double *vals, uint64_t nv, int64_t row_stride,
                                const int64_t *rows, const int64_t *prog, uint64_t n_prog, const double *consts,
                                uint64_t n_items, uint64_t tag, const uint8_t *tpl, const int64_t *tpl_off,
                                const int64_t *dpos, const int64_t *val_off, uint8_t *out, uint64_t cap,
                                int64_t *out_off, double *scratch, const void *to_string, const void *mem_free) {
    uint8_t head[128];
    uint64_t at = 0, tpl_size = (uint64_t)tpl_off[n_items];
    uint8_t *o = out;
    for (uint64_t i = 0; i < n; i++) {
        int64_t r = rows ? rows[i] : (int64_t)i;
        const double *v = vals + i * nv;
        if (prog) {
            if (run_program(vals + r * row_stride, prog, n_prog, consts, scratch, scratch + nv) != (int64_t)nv)
                return UINT64_MAX;
            v = scratch;
        }
        uint8_t *h = put_stamp(head, (uint64_t)lt[prog ? r : (int64_t)i], (uint8_t)stamp_tag);
        if (text) {
            h = put_next_sim_time(h, text, text_len, &at);
            if (!h)
                return UINT64_MAX;
        } else if (prog && to_string) {
            h = put_sim_time_repr(h, vals[r * row_stride], to_string, mem_free);
            if (!h)
                return UINT64_MAX;
        }
        uint64_t lh = (uint64_t)(h - head);
        if ((uint64_t)(o - out) + n_items * (11 + lh) + tpl_size > cap)
            return UINT64_MAX;
        out_off[i] = (int64_t)(o - out);
        o = put_items(o, head, lh, v, n_items, tag, tpl, tpl_off, dpos, val_off);
    }
    out_off[n] = (int64_t)(o - out);
    return (uint64_t)(o - out);
}

/* The trail's messages (foxglove_scene._TrailState.encode, below max_points): message j of the rows
 * sel[j] of a block whose first row is point n_before, its log time lt[sel[j]], its sim_time_s text the
 * j-th of text (separated by single spaces) or, text NULL, repr of times[sel[j] * t_stride] (to_string:
 * see put_sim_time_repr, the GIL held), the n_before + sel[j] + 1 points' records so far:
 * SceneUpdate field 2 = the entity's head, timestamp, metadata, field 11 (the line) = its head and the
 * records. At most cap bytes: returns the bytes written, or UINT64_MAX. */
EXPORT uint64_t lk_trail(uint64_t m, const int64_t *sel, const int64_t *lt, const uint8_t *text, uint64_t text_len,
                         uint64_t n_before, const uint8_t *head, uint64_t head_len, const uint8_t *line_head,
                         uint64_t line_head_len, const uint8_t *records, uint64_t rec_w, uint8_t *out, uint64_t cap,
                         int64_t *out_off, const double *times, int64_t t_stride, const void *to_string,
                         const void *mem_free) {
    uint8_t meta[160];
    uint64_t at = 0;
    uint8_t *o = out;
    for (uint64_t j = 0; j < m; j++) {
        uint8_t *h = put_stamp(meta, (uint64_t)lt[sel[j]], 0x0a);
        if (text) {
            h = put_next_sim_time(h, text, text_len, &at);
            if (!h)
                return UINT64_MAX;
        } else {
            h = to_string ? put_sim_time_repr(h, times[sel[j] * t_stride], to_string, mem_free) : NULL;
            if (!h)
                return UINT64_MAX;
        }
        uint64_t lm = (uint64_t)(h - meta);
        uint64_t n_rec = (n_before + (uint64_t)sel[j] + 1) * rec_w;
        uint64_t n_line = line_head_len + n_rec;
        uint8_t vl[10];
        uint64_t lvl = (uint64_t)(put_varint(vl, n_line) - vl);
        uint64_t n_ent = head_len + lm + 1 + lvl + n_line;
        if ((uint64_t)(o - out) + 11 + n_ent > cap)
            return UINT64_MAX;
        out_off[j] = (int64_t)(o - out);
        *o++ = 0x12;
        o = put_varint(o, n_ent);
        memcpy(o, head, head_len);
        o += head_len;
        memcpy(o, meta, lm);
        o += lm;
        *o++ = 0x5a;
        memcpy(o, vl, lvl);
        o += lvl;
        memcpy(o, line_head, line_head_len);
        o += line_head_len;
        memcpy(o, records, n_rec);
        o += n_rec;
    }
    out_off[m] = (int64_t)(o - out);
    return (uint64_t)(o - out);
}

/* /tf's FrameTransforms batches (McapLogger._tf_stream): n_ent entries, entry e with m[e] instants
 * lts[e][0 .. m[e]) (log ns, strictly increasing) and their rows of values vals[e] (m[e] rows of its
 * items' doubles); its items (frames) are items item0[e] .. item0[e] + n_items[e] of the templates (tpl,
 * tpl_off, dpos, val_off as lk_compose: val_off counts over all items, entry e's row starting at
 * val_off[item0[e]]), the static frames items static0 .. static0 + n_static (no doubles). One message
 * per distinct instant, in time order: for every entry having that instant, in entry order, its items,
 * then the static items, each the field `tag` holding the instant's timestamp (field 1) and the item.
 * Message j's log time goes to out_lt[j], its start to out_off[j] (out_off[count]: the end). Returns the
 * message count, UINT64_MAX when more than cap bytes or max_out messages, UINT64_MAX - 1 when an
 * entry's instants do not increase (the caller's reference then). */
EXPORT uint64_t lk_tf_merge(uint64_t n_ent, const uint64_t *lts_addr, const uint64_t *m, const uint64_t *vals_addr,
                            const int64_t *item0, const int64_t *n_items, uint64_t static0, uint64_t n_static,
                            uint64_t tag, const uint8_t *tpl, const int64_t *tpl_off, const int64_t *dpos,
                            const int64_t *val_off, uint8_t *out, uint64_t cap, int64_t *out_off, int64_t *out_lt,
                            uint64_t max_out) {
    uint64_t pos[64];
    if (n_ent > 64)
        return UINT64_MAX;
    for (uint64_t e = 0; e < n_ent; e++) {
        const int64_t *lt = (const int64_t *)(uintptr_t)lts_addr[e];
        for (uint64_t i = 1; i < m[e]; i++)
            if (!(lt[i] > lt[i - 1]))
                return UINT64_MAX - 1;
        pos[e] = 0;
    }
    uint8_t head[32];
    uint8_t *o = out;
    uint64_t count = 0;
    for (;;) {
        int found = 0;
        int64_t t = 0;
        for (uint64_t e = 0; e < n_ent; e++) {
            if (pos[e] < m[e]) {
                int64_t te = ((const int64_t *)(uintptr_t)lts_addr[e])[pos[e]];
                if (!found || te < t) {
                    t = te;
                    found = 1;
                }
            }
        }
        if (!found)
            break;
        if (count >= max_out)
            return UINT64_MAX;
        uint64_t lh = (uint64_t)(put_stamp(head, (uint64_t)t, 0x0a) - head);
        out_off[count] = (int64_t)(o - out);
        out_lt[count] = t;
        for (uint64_t e = 0; e <= n_ent; e++) {          /* e == n_ent: the static items */
            int64_t it0, it1;
            const double *row = NULL;
            if (e < n_ent) {
                if (pos[e] >= m[e] || ((const int64_t *)(uintptr_t)lts_addr[e])[pos[e]] != t)
                    continue;
                it0 = item0[e];
                it1 = item0[e] + n_items[e];
                uint64_t nv = (uint64_t)(val_off[it1] - val_off[it0]);
                row = (const double *)(uintptr_t)vals_addr[e] + pos[e] * nv;
                pos[e]++;
            } else {
                it0 = (int64_t)static0;
                it1 = (int64_t)(static0 + n_static);
            }
            for (int64_t it = it0; it < it1; it++) {
                int64_t t0 = tpl_off[it], t1 = tpl_off[it + 1];
                if ((uint64_t)(o - out) + 11 + lh + (uint64_t)(t1 - t0) > cap)
                    return UINT64_MAX;
                *o++ = (uint8_t)tag;
                o = put_varint(o, lh + (uint64_t)(t1 - t0));
                memcpy(o, head, lh);
                o += lh;
                memcpy(o, tpl + t0, (size_t)(t1 - t0));
                for (int64_t j = val_off[it]; j < val_off[it + 1]; j++)
                    memcpy(o + (dpos[j] - t0), row + (j - val_off[it0]), 8);
                o += t1 - t0;
            }
        }
        count++;
    }
    out_off[count] = (int64_t)(o - out);
    return count;
}

/* A component's SceneUpdates of one block in one call (FoxgloveSceneWriter.encode): with select, the
 * rows at or after the next instant (lk_select, eps 0: *next moves; without, every row), then for each
 * the message of lk_compose_rows (values by the program, the row's log time lt[row], sim_time_s = repr
 * of its time through to_string). cfg (built once per component, foxglove_scene._ComponentCodec):
 * stamp tag, nv, n_items, tag, tpl, tpl_off, dpos, val_off, prog, n_prog, consts, to_string, mem_free,
 * the largest column the program reads. res (4 n_block + 1): the selected rows at res[0 .. m), the
 * messages' starts at res[n_block .. n_block + m] (the last one the end), their lengths at
 * res[2 n_block + 1 ..] and log times at res[3 n_block + 1 ..]. Returns m, or UINT64_MAX (a column
 * outside the block's width, the messages longer than cap, no repr function). */
EXPORT uint64_t lk_scene_batch(const int64_t *cfg, const double *block, uint64_t n_block, int64_t row_stride,
                               uint64_t width, const int64_t *lt, int64_t select, double *next, double iv,
                               int64_t *res, uint8_t *out, uint64_t cap, double *scratch) {
    if (cfg[13] >= (int64_t)width || !cfg[11] || !cfg[12])
        return UINT64_MAX;
    uint64_t m = n_block;
    if (select)
        m = lk_select(block, n_block, row_stride, next, iv, 0.0, res);
    else
        for (uint64_t i = 0; i < n_block; i++)
            res[i] = (int64_t)i;
    if (m == 0) {
        res[n_block] = 0;
        return 0;
    }
    uint64_t total = lk_compose_rows(m, lt, (uint64_t)cfg[0], NULL, 0, block, (uint64_t)cfg[1], row_stride, res,
                                     (const int64_t *)(uintptr_t)cfg[8], (uint64_t)cfg[9],
                                     (const double *)(uintptr_t)cfg[10], (uint64_t)cfg[2], (uint64_t)cfg[3],
                                     (const uint8_t *)(uintptr_t)cfg[4], (const int64_t *)(uintptr_t)cfg[5],
                                     (const int64_t *)(uintptr_t)cfg[6], (const int64_t *)(uintptr_t)cfg[7], out, cap,
                                     res + n_block, scratch, (const void *)(uintptr_t)cfg[11],
                                     (const void *)(uintptr_t)cfg[12]);
    if (total == UINT64_MAX)
        return UINT64_MAX;
    int64_t *starts = res + n_block, *lengths = res + 2 * n_block + 1, *lts = res + 3 * n_block + 1;
    for (uint64_t i = 0; i < m; i++) {
        lengths[i] = starts[i + 1] - starts[i];
        lts[i] = lt[res[i]];
    }
    return m;
}
