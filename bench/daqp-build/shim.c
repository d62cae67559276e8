/*
 * qpgen's benchmarks: a three-function C interface to DAQP, so that the Rust side of a
 * benchmark holds one opaque pointer and never mirrors a DAQP struct. Its numbers are DAQP's
 * c_float: double, or float when DAQP is built with DAQP_SINGLE_PRECISION.
 *
 * It poses the weighted projection of y onto {x : A x <= b} as DAQP's QP
 *
 *     min 1/2 x' H x + f' x   s.t.   -inf <= A x <= b,   H = diag(w),  f = -W y,
 *
 * set up once per polytope (setup_daqp: Cholesky factor of H, M = A R^-1, row scaling).
 * Per query only f changes: qpgen_daqp_project writes f, forms the rest of the LDP that
 * depends on it (daqp_update_ldp with DAQP_UPDATE_v) and solves (daqp_solve). A cold
 * start also resets the working set (DAQP_UPDATE_sense, from an all-zero sense: every
 * row an ordinary inequality, none active); a warm start keeps the working set and its
 * factorization from the previous solve. A solve does not allocate.
 *
 * Built by bench/daqp-build together with DAQP's own sources (not part of this repository).
 * With QPGEN_DAQP_STATIC_HEAP (bare-metal targets, no heap) it also defines malloc, calloc and
 * free over a static arena: DAQP allocates only in its setup, once per polytope.
 */
#include <stdlib.h>
#include <string.h>

#include "api.h"
#include "utils.h"

#ifdef QPGEN_DAQP_STATIC_HEAP
/* A bump allocator over a static arena; free does nothing (setups are few and never freed in
 * a benchmark run). Blocks are 8-byte aligned; NULL when the arena is used up. */
#define QPGEN_DAQP_HEAP_BYTES 32768
static unsigned char qpgen_daqp_heap[QPGEN_DAQP_HEAP_BYTES] __attribute__((aligned(8)));
static size_t qpgen_daqp_heap_used;

void *malloc(size_t size)
{
    size_t start = (qpgen_daqp_heap_used + 7u) & ~(size_t)7u;
    if (size > QPGEN_DAQP_HEAP_BYTES - start)
        return NULL;
    qpgen_daqp_heap_used = start + size;
    return qpgen_daqp_heap + start;
}

void *calloc(size_t count, size_t size)
{
    unsigned char *p;
    if (size != 0 && count > (size_t)-1 / size)
        return NULL;
    p = malloc(count * size);
    if (p != NULL)
        memset(p, 0, count * size);
    return p;
}

void free(void *p)
{
    (void)p;
}
#endif

/* Everything one polytope needs: DAQP's workspace, the problem it points into, and the
 * problem's arrays (owned here; DAQP keeps pointers to them). */
struct qpgen_daqp {
    DAQPWorkspace work;
    DAQPProblem qp;
    DAQPResult res;
    int n;
    int m;            /* every constraint: the ms simple bounds, then the rows of A */
    int ms;           /* simple bounds */
    c_float *weights; /* w, the diagonal of H (n) */
    c_float *H;       /* diag(w), dense row-major (n x n) */
    c_float *f;       /* -W y of the latest query (n) */
    c_float *A;       /* the rows of A, row-major (m x n) */
    c_float *bupper;  /* b (m) */
    c_float *blower;  /* -DAQP_INF (m) */
    int *sense;      /* all zero (m) */
};

static void free_arrays(struct qpgen_daqp *s)
{
    free(s->weights);
    free(s->H);
    free(s->f);
    free(s->A);
    free(s->bupper);
    free(s->blower);
    free(s->sense);
    free(s);
}

/* Sets DAQP up for one polytope: a (m x n, row-major), b (m), w (n, positive), with
 * DAQP's default settings except primal_tol when that is positive (DAQP's default is 1e-6:
 * a point that violates no row by more than that is accepted).
 * Returns the handle, or NULL with DAQP's (negative) setup flag in *flag (-100 when out
 * of memory or when the dimensions are not positive). */
void *qpgen_daqp_setup_bounded(int n, int ms, int m, const c_float *a, const c_float *b,
                               const c_float *w, c_float primal_tol, int *flag);

void *qpgen_daqp_setup(int n, int m, const c_float *a, const c_float *b, const c_float *w,
                       c_float primal_tol, int *flag)
{
    return qpgen_daqp_setup_bounded(n, 0, m, a, b, w, primal_tol, flag);
}

/* As qpgen_daqp_setup, with ms simple bounds lo <= x_k <= hi for k < ms ahead of the m rows
 * of a (DAQP's own form of a box), their bounds given per query by
 * qpgen_daqp_project_bounds (infinite until then). */
void *qpgen_daqp_setup_bounded(int n, int ms, int m, const c_float *a, const c_float *b,
                               const c_float *w, c_float primal_tol, int *flag)
{
    struct qpgen_daqp *s;
    size_t nn, i;
    int setup;

    *flag = -100;
    if (n <= 0 || m <= 0 || ms < 0 || ms > n)
        return NULL;
    nn = (size_t)n;
    s = calloc(1, sizeof *s);
    if (s == NULL)
        return NULL;
    s->n = n;
    s->m = ms + m;
    s->ms = ms;
    s->weights = malloc(nn * sizeof(c_float));
    s->H = calloc(nn * nn, sizeof(c_float));
    s->f = calloc(nn, sizeof(c_float));
    s->A = malloc((size_t)m * nn * sizeof(c_float));
    s->bupper = malloc((size_t)(ms + m) * sizeof(c_float));
    s->blower = malloc((size_t)(ms + m) * sizeof(c_float));
    s->sense = calloc((size_t)(ms + m), sizeof(int));
    if (s->weights == NULL || s->H == NULL || s->f == NULL || s->A == NULL ||
        s->bupper == NULL || s->blower == NULL || s->sense == NULL) {
        free_arrays(s);
        return NULL;
    }
    memcpy(s->weights, w, nn * sizeof(c_float));
    for (i = 0; i < nn; i++)
        s->H[i * nn + i] = w[i];
    memcpy(s->A, a, (size_t)m * nn * sizeof(c_float));
    for (i = 0; i < (size_t)ms; i++)
        s->bupper[i] = DAQP_INF;
    memcpy(s->bupper + ms, b, (size_t)m * sizeof(c_float));
    for (i = 0; i < (size_t)(ms + m); i++)
        s->blower[i] = -DAQP_INF;

    s->qp.n = n;
    s->qp.m = ms + m;
    s->qp.ms = ms; /* the simple bounds come first, then the rows of A */
    s->qp.H = s->H;
    s->qp.f = s->f;
    s->qp.A = s->A;
    s->qp.bupper = s->bupper;
    s->qp.blower = s->blower;
    s->qp.sense = s->sense;
    s->qp.break_points = NULL;
    s->qp.nh = 0;
    s->qp.problem_type = 0;

    /* work.settings is NULL (calloc): DAQP allocates its default settings. */
    setup = setup_daqp(&s->qp, &s->work, NULL);
    if (setup < 0) { /* setup_daqp has freed what it allocated */
        *flag = setup;
        free_arrays(s);
        return NULL;
    }
    if (primal_tol > 0)
        s->work.settings->primal_tol = primal_tol;
    s->res.lam = NULL; /* no multipliers wanted */
    *flag = setup;
    return s;
}

/* Projects y (n) into x (n); warm != 0 keeps the working set of the previous solve.
 * Returns DAQP's exit flag (1 = optimal) and the iterations in *iterations. */
int qpgen_daqp_project(void *handle, const c_float *y, c_float *x, int warm, int *iterations)
{
    struct qpgen_daqp *s = handle;
    int i, update;

    for (i = 0; i < s->n; i++)
        s->f[i] = -s->weights[i] * y[i];
    update = daqp_update_ldp(warm ? DAQP_UPDATE_v : DAQP_UPDATE_v | DAQP_UPDATE_sense,
                             &s->work, &s->qp);
    if (update < 0) {
        *iterations = 0;
        return update;
    }
    s->res.x = x;
    daqp_solve(&s->res, &s->work);
    *iterations = s->res.iter;
    return s->res.exitflag;
}

/* qpgen_daqp_project with the simple bounds of qpgen_daqp_setup_bounded set to
 * lo <= x_k <= hi (ms entries each) first: DAQP updates its bounds (DAQP_UPDATE_d). */
int qpgen_daqp_project_bounds(void *handle, const c_float *y, const c_float *lo,
                              const c_float *hi, c_float *x, int warm, int *iterations)
{
    struct qpgen_daqp *s = handle;
    int i, update;

    for (i = 0; i < s->n; i++)
        s->f[i] = -s->weights[i] * y[i];
    for (i = 0; i < s->ms; i++) {
        s->blower[i] = lo[i];
        s->bupper[i] = hi[i];
    }
    update = DAQP_UPDATE_v | DAQP_UPDATE_d;
    if (!warm)
        update |= DAQP_UPDATE_sense;
    update = daqp_update_ldp(update, &s->work, &s->qp);
    if (update < 0) {
        *iterations = 0;
        return update;
    }
    s->res.x = x;
    daqp_solve(&s->res, &s->work);
    *iterations = s->res.iter;
    return s->res.exitflag;
}

/* Frees everything of a handle from qpgen_daqp_setup (NULL is allowed). */
void qpgen_daqp_free(void *handle)
{
    struct qpgen_daqp *s = handle;
    if (s == NULL)
        return;
    free_daqp_workspace(&s->work);
    free_daqp_ldp(&s->work);
    free_arrays(s);
}
