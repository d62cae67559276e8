/*
 * qpgen-bench: a three-function C interface to DAQP, so that the Rust side of the
 * benchmark holds one opaque pointer and never mirrors a DAQP struct.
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
 * Built by bench/build.rs together with DAQP's own sources (not part of this repository).
 */
#include <stdlib.h>
#include <string.h>

#include "api.h"
#include "utils.h"

/* Everything one polytope needs: DAQP's workspace, the problem it points into, and the
 * problem's arrays (owned here; DAQP keeps pointers to them). */
struct qpgen_daqp {
    DAQPWorkspace work;
    DAQPProblem qp;
    DAQPResult res;
    int n;
    int m;
    double *weights; /* w, the diagonal of H (n) */
    double *H;       /* diag(w), dense row-major (n x n) */
    double *f;       /* -W y of the latest query (n) */
    double *A;       /* the rows of A, row-major (m x n) */
    double *bupper;  /* b (m) */
    double *blower;  /* -DAQP_INF (m) */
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
void *qpgen_daqp_setup(int n, int m, const double *a, const double *b, const double *w,
                       double primal_tol, int *flag)
{
    struct qpgen_daqp *s;
    size_t nn, i;
    int setup;

    *flag = -100;
    if (n <= 0 || m <= 0)
        return NULL;
    nn = (size_t)n;
    s = calloc(1, sizeof *s);
    if (s == NULL)
        return NULL;
    s->n = n;
    s->m = m;
    s->weights = malloc(nn * sizeof(double));
    s->H = calloc(nn * nn, sizeof(double));
    s->f = calloc(nn, sizeof(double));
    s->A = malloc((size_t)m * nn * sizeof(double));
    s->bupper = malloc((size_t)m * sizeof(double));
    s->blower = malloc((size_t)m * sizeof(double));
    s->sense = calloc((size_t)m, sizeof(int));
    if (s->weights == NULL || s->H == NULL || s->f == NULL || s->A == NULL ||
        s->bupper == NULL || s->blower == NULL || s->sense == NULL) {
        free_arrays(s);
        return NULL;
    }
    memcpy(s->weights, w, nn * sizeof(double));
    for (i = 0; i < nn; i++)
        s->H[i * nn + i] = w[i];
    memcpy(s->A, a, (size_t)m * nn * sizeof(double));
    memcpy(s->bupper, b, (size_t)m * sizeof(double));
    for (i = 0; i < (size_t)m; i++)
        s->blower[i] = -DAQP_INF;

    s->qp.n = n;
    s->qp.m = m;
    s->qp.ms = 0; /* no simple bounds: every row is a row of A */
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
int qpgen_daqp_project(void *handle, const double *y, double *x, int warm, int *iterations)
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
