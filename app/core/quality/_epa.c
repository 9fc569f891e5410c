/* _epa: the facet of a 6-D convex hull nearest the origin, by expansion (EPA) of an inner polytope
 * kept as an incremental beneath-beyond hull. The engine of quality.epsilon_metric.epsilon_of_wrenches (its
 * docstring gives the method; tests/benchmarks/bench_quality.py measures it).
 *
 * Start from a simplex of the points; then repeatedly take the inner polytope's facet nearest the
 * origin (a heap by offset) and its support point over ALL points: if the support is within `gap` of
 * the facet's offset the facet supports the whole hull and the search ends; otherwise the support point
 * is inserted (the facets it sees are removed and the horizon is coned to it).
 *
 * Why it is not scipy: qhull's facets are several times dearer and scipy rebuilds its arrays on every
 * incremental add_points, so growing an inner polytope through scipy cost a sizeable part of the full
 * hull. Here a facet is cheap: a new facet's plane is pivoted about its horizon ridge (30 flops, no
 * solve), its ridges are matched by hashing vertex tags (no sorting), and nothing else is kept.
 *
 * The points are a joggled copy of the wrenches (the caller adds the joggle), so the hull is simplicial
 * in exact arithmetic. An inconsistency that floating point makes (a horizon that is not a closed
 * manifold, a singular plane) is reported as status ERROR and the caller falls back to qhull.
 *
 * Then the polish: the facets within `within` of the nearest are refitted to the original (unjoggled)
 * wrenches at their vertices and their true supports over the wrenches taken, with that of the best
 * sampled direction; the smallest is the value returned, the offset of a supporting plane of the true
 * hull, so never below its nearest facet, and equal to it but for near-ties within the joggle.
 *
 * expand(points, wrenches, upper, u_upper, gap, within): points the joggled wrenches, both C-contiguous
 * (N, 6) float64; upper and u_upper (6 float64) a known upper bound on the nearest facet's offset (a
 * sampled support value) and its direction; gap the stopping tolerance; within the band above the
 * nearest offset of the facets polished and returned. Returns (status, lower, value, direction,
 * vertices, normals, offsets, n_members, iterations): status OK / STALLED (a support point was a vertex
 * already: rounding) / ERROR (then only status means anything), the nearest offset `lower` of the
 * inner polytope, the polished value and its unit direction (6 float64), then (k, 6) int32 vertex
 * indices, (k, 6) float64 normals and (k,) offsets of the facets in the band, as bytes.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define D 6
enum { OK = 0, STALLED = 1, ERROR = 2 };

typedef struct {
    int v[D];      /* vertex indices into the points */
    int nb[D];     /* nb[i]: the facet across the ridge that omits v[i] */
    double n[D];   /* outward unit normal */
    double d;      /* offset of the plane n . x = d from the origin */
    unsigned mark; /* visibility stamp of the insertion that last looked at it */
    int alive;
} Facet;

typedef struct {
    double d;
    int f;
} Item;

typedef struct {
    const double *P;
    int N;
    double scale, c[D];
    Facet *F;
    int nF, capF;
    Item *heap;
    int nH, capH;
    char *member;
    uint64_t *tag; /* tag(j) of each point */
    int n_members;
    unsigned stamp;
    int *list;
    int cap_list; /* visible facets of one insertion */
    uint64_t *hkey;
    int *hval;
    unsigned *hstamp;
    int hcap;
    unsigned hgen;
    int error;
} Hull;

static int grow(void **p, int *cap, int need, size_t size) {
    if (need <= *cap) return 0;
    int cap2 = *cap ? *cap : 64;
    while (cap2 < need) cap2 *= 2;
    void *q = realloc(*p, (size_t)cap2 * size);
    if (!q) return -1;
    *p = q;
    *cap = cap2;
    return 0;
}

static double dot(const double *a, const double *b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5];
}

/* --- heap of facets by offset (lazy deletion: dead facets are skipped when popped) --- */

static int heap_push(Hull *h, int f) {
    if (grow((void **)&h->heap, &h->capH, h->nH + 1, sizeof(Item))) return -1;
    int i = h->nH++;
    Item it = {h->F[f].d, f};
    while (i > 0) {
        int p = (i - 1) / 2;
        if (h->heap[p].d <= it.d) break;
        h->heap[i] = h->heap[p];
        i = p;
    }
    h->heap[i] = it;
    return 0;
}

static int heap_min_alive(Hull *h) { /* the nearest alive facet, left on the heap; -1 if none */
    while (h->nH > 0 && !h->F[h->heap[0].f].alive) {
        Item last = h->heap[--h->nH];
        int i = 0;
        for (;;) {
            int l = 2 * i + 1, r = l + 1, m = i;
            double dm = last.d;
            if (l < h->nH && h->heap[l].d < dm) m = l, dm = h->heap[l].d;
            if (r < h->nH && h->heap[r].d < dm) m = r;
            if (m == i) break;
            h->heap[i] = h->heap[m];
            i = m;
        }
        if (h->nH > 0) h->heap[i] = last;
    }
    return h->nH > 0 ? h->heap[0].f : -1;
}

/* --- facets --- */

/* The plane through the points X[v[0..5]]: solve (x_k - c) . m = 1 by Gaussian elimination with partial
 * pivoting (c is interior, so m points outward whatever the vertex order); n = m / |m|, d = n . c + 1 / |m|.
 * -1 if a pivot is at most `tiny` (the points are affinely dependent to that scale). */
static int fit_plane(const double *X, const int *v, const double *c, double tiny, double *n, double *d) {
    double A[D][D + 1];
    for (int k = 0; k < D; k++) {
        const double *p = X + (size_t)v[k] * D;
        for (int j = 0; j < D; j++) A[k][j] = p[j] - c[j];
        A[k][D] = 1.0;
    }
    for (int k = 0; k < D; k++) {
        int piv = k;
        for (int i = k + 1; i < D; i++)
            if (fabs(A[i][k]) > fabs(A[piv][k])) piv = i;
        if (fabs(A[piv][k]) <= tiny) return -1;
        if (piv != k)
            for (int j = k; j <= D; j++) {
                double t = A[k][j];
                A[k][j] = A[piv][j];
                A[piv][j] = t;
            }
        for (int i = k + 1; i < D; i++) {
            double r = A[i][k] / A[k][k];
            for (int j = k + 1; j <= D; j++) A[i][j] -= r * A[k][j];
        }
    }
    double m[D], norm = 0.0;
    for (int k = D - 1; k >= 0; k--) {
        double s = A[k][D];
        for (int j = k + 1; j < D; j++) s -= A[k][j] * m[j];
        m[k] = s / A[k][k];
        norm += m[k] * m[k];
    }
    norm = sqrt(norm);
    if (!(norm > 0.0) || !isfinite(norm)) return -1;
    for (int j = 0; j < D; j++) n[j] = m[j] / norm;
    *d = dot(n, c) + 1.0 / norm;
    return 0;
}

/* The plane of a new facet: it holds the horizon ridge shared by the visible facet f and the hidden
 * facet g, so its normal is in the pencil of theirs; the combination through the apex p (above f by
 * a > 0, below g by b <= 0) is  -b (n_f, d_f) + a (n_g, d_g), normalised. 30 flops instead of a solve.
 * Its drift over generations (vertices off their facet's plane) stays under 1e-15 of the largest
 * coordinate on the benchmark's grasps, far below the joggle; the polish refits the planes it uses. */
static int pivot_plane(Hull *h, int nf, int f, int g, const double *p) {
    Facet *F = &h->F[nf], *A = &h->F[f], *B = &h->F[g];
    double a = dot(A->n, p) - A->d, b = dot(B->n, p) - B->d, norm = 0.0;
    for (int j = 0; j < D; j++) {
        F->n[j] = a * B->n[j] - b * A->n[j];
        norm += F->n[j] * F->n[j];
    }
    norm = sqrt(norm);
    if (!(norm > 1e-13) || !isfinite(norm)) return -1;
    double inv = 1.0 / norm;
    for (int j = 0; j < D; j++) F->n[j] *= inv;
    F->d = (a * B->d - b * A->d) * inv;
    return 0;
}

static int new_facet(Hull *h) {
    if (grow((void **)&h->F, &h->capF, h->nF + 1, sizeof(Facet))) return -1;
    Facet *f = &h->F[h->nF];
    memset(f, 0, sizeof(Facet));
    f->alive = 1;
    return h->nF++;
}


/* --- ridge matching: the new facets' ridges through the apex, keyed by their other 4 vertices --- */

/* A vertex's 64-bit tag (splitmix64 of its index): a set of vertices is keyed by the sum of its tags,
 * so the 5 ridges of a facet are keyed by subtractions, with no sorting. Two different sets share a key
 * with probability 2^-64 per pair; a false match would leave ridges waiting and report ERROR. */
static uint64_t tag(int j) {
    uint64_t z = (uint64_t)j + 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/* Link facet f's ridge at position pos with the new facet that shares it, or leave it waiting.
 * Returns the change in the number of ridges waiting for a partner. */
static int match_ridge(Hull *h, int f, int pos, uint64_t key) {
    unsigned mask = (unsigned)h->hcap - 1;
    unsigned i = (unsigned)((key * 0x9E3779B97F4A7C15ull) >> 40) & mask;
    for (;; i = (i + 1) & mask) {
        if (h->hstamp[i] != h->hgen) { /* empty: wait here */
            h->hstamp[i] = h->hgen;
            h->hkey[i] = key;
            h->hval[i] = f << 3 | pos; /* facet and position, no division to undo */
            return 1;
        }
        if (h->hkey[i] == key && h->hval[i] >= 0) {
            int g = h->hval[i] >> 3, gpos = h->hval[i] & 7;
            h->F[f].nb[pos] = g;
            h->F[g].nb[gpos] = f;
            h->hval[i] = -1; /* matched: keep the slot so later probes pass over it */
            return -1;
        }
    }
}

/* Add point j, which sees facet f0: remove the facets it sees, cone the horizon to it. */
static int insert(Hull *h, int j, int f0) {
    const double *p = h->P + (size_t)j * D;
    unsigned vis = h->stamp + 1, invis = h->stamp + 2;
    h->stamp += 2;
    int n = 0;
    if (grow((void **)&h->list, &h->cap_list, 1, sizeof(int))) return -1;
    h->list[n++] = f0;
    h->F[f0].mark = vis;
    int ridges = 0;
    for (int k = 0; k < n; k++) {
        Facet *f = &h->F[h->list[k]];
        for (int i = 0; i < D; i++) {
            int g = f->nb[i];
            Facet *fg = &h->F[g];
            if (fg->mark == vis) continue;
            if (fg->mark != invis) {
                if (dot(fg->n, p) - fg->d > 0.0) {
                    fg->mark = vis;
                    if (grow((void **)&h->list, &h->cap_list, n + 1, sizeof(int))) return -1;
                    h->list[n++] = g;
                    f = &h->F[h->list[k]];
                    continue;
                }
                fg->mark = invis;
            }
            ridges++;
        }
    }
    int need = 16;
    while (need < 2 * ridges * (D - 1)) need *= 2; /* at most half full */
    if (need > h->hcap) {
        free(h->hkey), free(h->hval), free(h->hstamp);
        h->hkey = malloc((size_t)need * sizeof(uint64_t));
        h->hval = malloc((size_t)need * sizeof(int));
        h->hstamp = calloc((size_t)need, sizeof(unsigned));
        if (!h->hkey || !h->hval || !h->hstamp) return -1;
        h->hcap = need;
        h->hgen = 0;
    }
    h->hgen++;
    int waiting = 0;
    for (int k = 0; k < n; k++) {
        int fv = h->list[k];
        for (int i = 0; i < D; i++) {
            int g = h->F[fv].nb[i];
            if (h->F[g].mark != invis) continue;
            int nf = new_facet(h);
            if (nf < 0) return -1;
            Facet *f = &h->F[fv], *F = &h->F[nf];
            memcpy(F->v, f->v, sizeof F->v);
            F->v[i] = j;
            F->nb[i] = g;
            int back = 0;
            for (; back < D && h->F[g].nb[back] != fv; back++) {
            }
            if (back == D) return h->error = 1, 0;
            h->F[g].nb[back] = nf;
            if (pivot_plane(h, nf, fv, g, p)) return h->error = 1, 0;
            uint64_t tags[D], sum = 0; /* the ridge omitting v[pos] (and the apex v[i]): sum - tags[pos] */
            for (int pos = 0; pos < D; pos++) sum += tags[pos] = pos == i ? 0 : h->tag[F->v[pos]];
            for (int pos = 0; pos < D; pos++)
                if (pos != i) waiting += match_ridge(h, nf, pos, sum - tags[pos]);
            if (heap_push(h, nf)) return -1;
        }
    }
    if (waiting != 0) return h->error = 1, 0; /* the horizon is not a closed manifold */
    for (int k = 0; k < n; k++) h->F[h->list[k]].alive = 0;
    h->member[j] = 1;
    h->n_members++;
    return 0;
}

/* The first simplex: 7 affinely independent points of large volume, greedily: the longest point, then
 * each time the point furthest from the affine hull of those chosen. */
static int simplex(Hull *h, int *S) {
    double basis[D][D];
    const double *P = h->P;
    double bn = -1.0;
    S[0] = 0;
    for (int j = 0; j < h->N; j++) {
        double q = dot(P + (size_t)j * D, P + (size_t)j * D);
        if (q > bn) bn = q, S[0] = j;
    }
    for (int k = 1; k <= D; k++) {
        double br = -1.0, bv[D];
        for (int j = 0; j < h->N; j++) {
            double r[D];
            for (int t = 0; t < D; t++) r[t] = P[(size_t)j * D + t] - P[(size_t)S[0] * D + t];
            for (int b = 0; b < k - 1; b++) {
                double a = dot(r, basis[b]);
                for (int t = 0; t < D; t++) r[t] -= a * basis[b][t];
            }
            double q = sqrt(dot(r, r));
            if (q > br) {
                br = q, S[k] = j;
                memcpy(bv, r, sizeof bv);
            }
        }
        if (br <= 1e-9 * h->scale) return -1; /* the points span fewer than 6 dimensions */
        for (int t = 0; t < D; t++) basis[k - 1][t] = bv[t] / br;
    }
    return 0;
}

static int build(Hull *h) {
    int S[D + 1];
    if (simplex(h, S)) return h->error = 1, 0;
    for (int t = 0; t < D; t++) {
        h->c[t] = 0.0;
        for (int k = 0; k <= D; k++) h->c[t] += h->P[(size_t)S[k] * D + t] / (D + 1);
    }
    for (int a = 0; a <= D; a++) { /* facet a omits vertex a; across its ridge without vertex b is facet b */
        int f = new_facet(h);
        if (f < 0) return -1;
        for (int b = 0, pos = 0; b <= D; b++)
            if (b != a) {
                h->F[f].v[pos] = S[b];
                h->F[f].nb[pos] = b;
                pos++;
            }
        if (fit_plane(h->P, h->F[f].v, h->c, 1e-13 * h->scale, h->F[f].n, &h->F[f].d)) return h->error = 1, 0;
        if (heap_push(h, f)) return -1;
    }
    for (int k = 0; k <= D; k++) h->member[S[k]] = 1;
    h->n_members = D + 1;
    return 0;
}

/* The expansion; -1 if out of memory, else the status. Touches no Python object (runs without the GIL). */
static int search(Hull *h, double *lower, double *upper, double *u_upper, double gap, int *iterations) {
    if (build(h)) return -1;
    while (!h->error) {
        int f = heap_min_alive(h);
        if (f < 0) return ERROR;
        *lower = h->F[f].d;
        if (*upper <= *lower + gap) return OK; /* the nearest facet is within gap of a supporting plane */
        int jb = 0;
        double hb = -INFINITY;
        for (int j = 0; j < h->N; j++) {
            double s = dot(h->F[f].n, h->P + (size_t)j * D);
            if (s > hb) hb = s, jb = j;
        }
        if (hb < *upper) {
            *upper = hb;
            memcpy(u_upper, h->F[f].n, D * sizeof(double));
        }
        if (*upper <= *lower + gap || *upper <= gap) return OK; /* a GWS facet, or the origin is outside */
        if (h->member[jb]) return STALLED;                      /* rounding: the support is a vertex already */
        if (insert(h, jb, f)) return -1;
        ++*iterations;
    }
    return ERROR;
}

static double support(const double *X, int N, const double *u) { /* max_j u . x_j */
    double best = -INFINITY;
    for (int j = 0; j < N; j++) best = fmax(best, dot(u, X + (size_t)j * D));
    return best;
}

/* The polish: each facet within `within` of `lower` refitted to the original points W at its vertices (its
 * own normal where those are affinely dependent to 1e-9 of the scale), and u_upper, each with its true
 * support over W; the smallest, a supporting plane of conv(W), goes to value / u. */
static void polish(const Hull *h, const double *W, double lower, double within, const double *u_upper,
                   double *value, double *u) {
    memcpy(u, u_upper, D * sizeof(double));
    *value = support(W, h->N, u);
    for (int f = 0; f < h->nF; f++) {
        const Facet *F = &h->F[f];
        if (!F->alive || F->d > lower + within) continue;
        double n[D], d;
        if (fit_plane(W, F->v, h->c, 1e-9 * h->scale, n, &d)) memcpy(n, F->n, sizeof n);
        double s = support(W, h->N, n);
        if (s < *value) *value = s, memcpy(u, n, sizeof n);
    }
}

static PyObject *expand(PyObject *self, PyObject *args) {
    Py_buffer pts, wr, ub;
    double upper, gap, within;
    if (!PyArg_ParseTuple(args, "y*y*dy*dd", &pts, &wr, &upper, &ub, &gap, &within)) return NULL;
    PyObject *result = NULL;
    Hull h;
    memset(&h, 0, sizeof h);
    h.P = pts.buf;
    h.N = (int)(pts.len / (D * sizeof(double)));
    double u_upper[D];
    if (h.N < D + 1 || pts.len != (Py_ssize_t)h.N * D * (Py_ssize_t)sizeof(double) || wr.len != pts.len ||
        ub.len != D * sizeof(double)) {
        PyErr_SetString(PyExc_ValueError, "expand: need 7 or more points of 6 float64 coordinates, and as many wrenches");
        goto done;
    }
    memcpy(u_upper, ub.buf, sizeof u_upper);
    const double *W = wr.buf;
    for (Py_ssize_t i = 0; i < (Py_ssize_t)h.N * D; i++) {
        if (!isfinite(h.P[i]) || !isfinite(W[i])) {
            PyErr_SetString(PyExc_ValueError, "expand: the points must be finite");
            goto done;
        }
        h.scale = fmax(h.scale, fabs(h.P[i]));
    }
    h.member = calloc((size_t)h.N, 1);
    h.tag = malloc((size_t)h.N * sizeof(uint64_t));
    if (!h.member || !h.tag) goto nomem;
    for (int j = 0; j < h.N; j++) h.tag[j] = tag(j);
    int iterations = 0;
    double lower = 0.0;
    int status;
    Py_BEGIN_ALLOW_THREADS;
    status = search(&h, &lower, &upper, u_upper, gap, &iterations);
    Py_END_ALLOW_THREADS;
    if (status < 0) goto nomem;
    double value = upper, u[D];
    memcpy(u, u_upper, sizeof u);
    if (status != ERROR) polish(&h, W, lower, within, u_upper, &value, u);
    int k = 0;
    for (int f = 0; f < h.nF; f++) k += h.F[f].alive && h.F[f].d <= lower + within;
    PyObject *verts = PyBytes_FromStringAndSize(NULL, (Py_ssize_t)k * D * sizeof(int));
    PyObject *normals = PyBytes_FromStringAndSize(NULL, (Py_ssize_t)k * D * sizeof(double));
    PyObject *offsets = PyBytes_FromStringAndSize(NULL, (Py_ssize_t)k * sizeof(double));
    PyObject *direction = PyBytes_FromStringAndSize((const char *)u, sizeof u);
    if (verts && normals && offsets && direction) {
        int *V = (int *)PyBytes_AS_STRING(verts);
        double *Nn = (double *)PyBytes_AS_STRING(normals), *O = (double *)PyBytes_AS_STRING(offsets);
        for (int f = 0, r = 0; f < h.nF; f++)
            if (h.F[f].alive && h.F[f].d <= lower + within) {
                memcpy(V + (size_t)r * D, h.F[f].v, D * sizeof(int));
                memcpy(Nn + (size_t)r * D, h.F[f].n, D * sizeof(double));
                O[r++] = h.F[f].d;
            }
        result = Py_BuildValue("iddNNNNii", status, lower, value, direction, verts, normals, offsets, h.n_members,
                               iterations);
    } else {
        Py_XDECREF(verts), Py_XDECREF(normals), Py_XDECREF(offsets), Py_XDECREF(direction);
    }
    goto done;
nomem:
    PyErr_NoMemory();
done:
    free(h.F), free(h.heap), free(h.member), free(h.tag), free(h.list), free(h.hkey), free(h.hval), free(h.hstamp);
    PyBuffer_Release(&pts), PyBuffer_Release(&wr), PyBuffer_Release(&ub);
    return result;
}

static PyMethodDef methods[] = {
    {"expand", expand, METH_VARARGS, "Nearest facets of a 6-D hull by expansion; see the module source."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_epa", "6-D hull expansion for epsilon.", -1, methods};

PyMODINIT_FUNC PyInit__epa(void) { return PyModule_Create(&module); }
