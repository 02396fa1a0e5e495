/* Benchmark of the character evaluator (hfc_character_eval.h) at the size of a MakeHuman body:
 * 13,380 vertices, 160 joints (random tree, 0-3 dofs each), 8 skin influences, 1,500 graph nodes
 * with 8 node slots per vertex, 27 landmarks, 10 blendshapes. Built and run by
 * bench/character_eval.sh; prints milliseconds per call, the minimum and the median over the
 * repetitions (on a shared machine the minimum is the better estimate of the cost).
 *   character_eval [REPS] [THREADS]          defaults: 200, 1 */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "character/hfc_character_eval.h"
#include "core/hfc_error.h"
#include "core/hfc_threads.h"
#include "hfc_test_character.h"

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return x < y ? -1 : x > y;
}

/* Sorts v; returns the median and sets *lo to the minimum. */
static double median(double *v, int n, double *lo) {
  qsort(v, (size_t)n, sizeof *v, cmp);
  *lo = v[0];
  return v[n / 2];
}

static double *rnd(uint64_t *s, size_t n, double lo, double hi) {
  double *v = malloc((n ? n : 1) * sizeof *v);
  if (!v) exit(1);
  for (size_t i = 0; i < n; i++) v[i] = hfc_tc_range(s, lo, hi);
  return v;
}

int main(int argc, char **argv) {
  int reps = argc > 1 ? atoi(argv[1]) : 200, threads = argc > 2 ? atoi(argv[2]) : 1;
  if (reps < 1 || threads < 0) {
    fprintf(stderr, "usage: character_eval [REPS] [THREADS]\n");
    return 2;
  }
  hfc_threads_set(threads);
  const hfc_test_character_size z = {.n_vertices = 13380,
                                     .n_joints = 160,
                                     .n_influences = 8,
                                     .n_nodes = 1500,
                                     .n_vertex_nodes = 8,
                                     .n_landmarks = 27,
                                     .n_blendshapes = 10,
                                     .max_joint_dofs = 3};
  hfc_character *c = NULL;
  if (hfc_tc_character(1, &z, &c) < 0) return 1;
  uint64_t s = 9;
  size_t nv = z.n_vertices, nn = z.n_nodes, nd = c->skeleton.n_dofs, nl = z.n_landmarks;
  double *theta = rnd(&s, nd, -1, 1), *alpha = rnd(&s, 3, -1, 1), *t = rnd(&s, 3, -1, 1),
         *A = rnd(&s, 3 * nn, -0.5, 0.5), *T = rnd(&s, 3 * nn, -0.1, 0.1),
         *d = rnd(&s, 3 * nv, -0.01, 0.01), *beta = rnd(&s, z.n_blendshapes, -1, 1);
  double *dY = rnd(&s, 3 * nv, -1, 1), *dL = rnd(&s, 3 * nl, -1, 1), *Y = rnd(&s, 3 * nv, 0, 0);
  double *g[7] = {rnd(&s, nd, 0, 0),
                  rnd(&s, 3, 0, 0),
                  rnd(&s, 3, 0, 0),
                  rnd(&s, 3 * nn, 0, 0),
                  rnd(&s, 3 * nn, 0, 0),
                  rnd(&s, 3 * nv, 0, 0),
                  rnd(&s, z.n_blendshapes, 0, 0)};
  hfc_character_params p = {theta, alpha, t, A, T, d, beta};
  hfc_character_grads all = {g[0], g[1], g[2], g[3], g[4], g[5], g[6]};
  hfc_character_grads pose = {.theta = g[0], .alpha = g[1], .t = g[2]};
  double *te = malloc((size_t)reps * sizeof *te), *tv = malloc((size_t)reps * sizeof *tv),
         *tp = malloc((size_t)reps * sizeof *tp);
  if (!te || !tv || !tp) return 1;
  printf(
      "character_eval: %zu vertices, %zu joints (%zu dofs), %zu influences, %zu nodes x %zu "
      "slots, %zu landmarks, %zu blendshapes; %d reps, %d thread(s)\n",
      nv, z.n_joints, nd, z.n_influences, nn, z.n_vertex_nodes, nl, z.n_blendshapes, reps,
      hfc_threads_get());
  for (int m = 0; m < 2; m++) {
    hfc_character_eval_opts opts = {m ? HFC_SKINNING_LBS : HFC_SKINNING_DQS};
    hfc_character_eval *ev = NULL;
    if (hfc_character_eval_create(c, &opts, &ev) < 0) {
      fprintf(stderr, "character_eval: %s\n", hfc_error_message());
      return 1;
    }
    /* Warm-up: first touch of the evaluator's buffers. */
    hfc_character_eval_run(ev, &p, Y, NULL);
    hfc_character_eval_vjp(ev, dY, dL, &all);
    for (int r = 0; r < reps; r++) {
      double t0 = now_s();
      hfc_character_eval_run(ev, &p, Y, NULL);
      double t1 = now_s();
      hfc_character_eval_vjp(ev, dY, dL, &all);
      double t2 = now_s();
      hfc_character_eval_vjp(ev, dY, dL, &pose);
      double t3 = now_s();
      te[r] = t1 - t0, tv[r] = t2 - t1, tp[r] = t3 - t2;
    }
    double e0, v0, q0, e = median(te, reps, &e0), v = median(tv, reps, &v0),
                       q = median(tp, reps, &q0);
    printf(
        "  %s  min:    eval %7.3f ms  VJP (all grads) %7.3f ms  eval+VJP %7.3f ms  "
        "VJP (theta, alpha, t) %7.3f ms\n",
        m ? "LBS" : "DQS", 1e3 * e0, 1e3 * v0, 1e3 * (e0 + v0), 1e3 * q0);
    printf(
        "  %s  median: eval %7.3f ms  VJP (all grads) %7.3f ms  eval+VJP %7.3f ms  "
        "VJP (theta, alpha, t) %7.3f ms\n",
        m ? "LBS" : "DQS", 1e3 * e, 1e3 * v, 1e3 * (e + v), 1e3 * q);
    hfc_character_eval_free(ev);
  }
  hfc_character_free(c);
  free(theta), free(alpha), free(t), free(A), free(T), free(d), free(beta), free(dY), free(dL);
  free(Y), free(te), free(tv), free(tp);
  for (int k = 0; k < 7; k++) free(g[k]);
  return 0;
}
