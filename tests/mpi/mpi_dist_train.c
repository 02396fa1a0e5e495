/* Data-parallel training check for nn/hfc_nn_dist: a 2-layer MLP (6 -> 16 tanh -> 3) trained
 * with Adam on a fixed synthetic regression stream. Every process takes an equal share of each
 * global batch, gradients are all-reduced, and rank 0 writes a checkpoint. Runs under any
 * process count that divides the global batch; the weights must not depend on it (beyond
 * float rounding of the gradient sums).
 *
 *   mpi_dist_train OUT.safetensors [STEPS [GLOBAL_BATCH]]   (under mpirun)
 *   mpi_dist_train --compare A.safetensors B.safetensors TOL
 * Exit 0 ok, 1 failure, 77 when this build has no MPI. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "io/hfc_safetensors.h"
#include "nn/hfc_nn_ckpt.h"
#include "nn/hfc_nn_dist.h"
#include "nn/hfc_nn_init.h"
#include "nn/hfc_nn_optim.h"

enum { IN = 6, HID = 16, OUT = 3 };

typedef struct {
  float w1[HID * IN], b1[HID], w2[OUT * HID], b2[OUT];
  float g1[HID * IN], gb1[HID], g2[OUT * HID], gb2[OUT];
} mlp;

static void sample(uint64_t k, float *x, float *t) {
  hfc_nn_rng r;
  hfc_nn_rng_seed(&r, 2024, k);
  for (int i = 0; i < IN; i++) x[i] = (float)(hfc_nn_rng_uniform(&r) * 2 - 1);
  t[0] = (float)sin(2 * x[0] + x[1]);
  t[1] = (float)(x[2] * x[3] - 0.5 * x[4]);
  t[2] = (float)cos(x[5] - x[0]);
}

/* Adds d(0.5 |y - t|^2) / d(params) * scale to the gradients; returns the sample loss. */
static double backprop(mlp *m, const float *x, const float *t, float scale) {
  float h[HID], y[OUT], dy[OUT], dh[HID];
  for (int j = 0; j < HID; j++) {
    float a = m->b1[j];
    for (int i = 0; i < IN; i++) a += m->w1[j * IN + i] * x[i];
    h[j] = tanhf(a);
  }
  double loss = 0;
  for (int o = 0; o < OUT; o++) {
    float a = m->b2[o];
    for (int j = 0; j < HID; j++) a += m->w2[o * HID + j] * h[j];
    y[o] = a;
    dy[o] = (y[o] - t[o]) * scale;
    loss += 0.5 * (double)(y[o] - t[o]) * (y[o] - t[o]);
  }
  for (int j = 0; j < HID; j++) dh[j] = 0;
  for (int o = 0; o < OUT; o++) {
    m->gb2[o] += dy[o];
    for (int j = 0; j < HID; j++) {
      m->g2[o * HID + j] += dy[o] * h[j];
      dh[j] += dy[o] * m->w2[o * HID + j];
    }
  }
  for (int j = 0; j < HID; j++) {
    float da = dh[j] * (1 - h[j] * h[j]);
    m->gb1[j] += da;
    for (int i = 0; i < IN; i++) m->g1[j * IN + i] += da * x[i];
  }
  return loss;
}

static int compare(const char *a, const char *b, double tol) {
  hfc_safetensors_file *fa, *fb;
  if (hfc_safetensors_read(a, &fa) < 0 || hfc_safetensors_read(b, &fb) < 0) {
    fprintf(stderr, "mpi_dist_train: %s\n", hfc_error_message());
    return 1;
  }
  double worst = 0;
  size_t n_compared = 0;
  for (size_t i = 0; i < hfc_safetensors_count(fa); i++) {
    const hfc_st_entry *e = hfc_safetensors_at(fa, i), *o = hfc_safetensors_find(fb, e->name);
    if (!o || o->dtype != HFC_ST_F32 || e->dtype != HFC_ST_F32 ||
        hfc_safetensors_numel(o->shape, o->n_dims) != hfc_safetensors_numel(e->shape, e->n_dims)) {
      fprintf(stderr, "mpi_dist_train: %s: tensor \"%s\" missing or different in %s\n", a, e->name, b);
      return 1;
    }
    const float *pa = e->data, *pb = o->data;
    for (int64_t k = 0; k < hfc_safetensors_numel(e->shape, e->n_dims); k++) {
      worst = fmax(worst, fabs((double)pa[k] - pb[k]));
      n_compared++;
    }
  }
  printf("compared %zu values: max |difference| %.3g (tolerance %.3g)\n", n_compared, worst, tol);
  hfc_safetensors_free(fa);
  hfc_safetensors_free(fb);
  return worst <= tol ? 0 : 1;
}

int main(int argc, char **argv) {
  if (argc == 5 && strcmp(argv[1], "--compare") == 0) return compare(argv[2], argv[3], atof(argv[4]));
  if (argc < 2) {
    fprintf(stderr, "usage: mpi_dist_train OUT.safetensors [STEPS [GLOBAL_BATCH]]\n");
    return 2;
  }
  int steps = argc > 2 ? atoi(argv[2]) : 20, gb = argc > 3 ? atoi(argv[3]) : 16;
  hfc_nn_dist *d;
  if (hfc_nn_dist_init(&argc, &argv, &d) < 0) {
    fprintf(stderr, "mpi_dist_train: %s\n", hfc_error_message());
    return hfc_error_code() == HFC_EUNSUPPORTED ? 77 : 1;
  }
  int rank = hfc_nn_dist_rank(d), size = hfc_nn_dist_size(d), rc = 1;
  hfc_nn_optim *opt = NULL;
  static mlp m;
  if (gb % size) {
    fprintf(stderr, "mpi_dist_train: %d processes do not divide the batch of %d\n", size, gb);
    goto out;
  }
  /* nn.Linear's default initialisation; rank 0's values are broadcast anyway. */
  hfc_nn_init_kaiming_uniform(m.w1, (int64_t[]){HID, IN}, 2, sqrt(5.0), 0, HFC_NN_GAIN_LEAKY_RELU, 1,
                              hfc_nn_stream_of("fc1.weight"));
  hfc_nn_init_kaiming_uniform(m.w2, (int64_t[]){OUT, HID}, 2, sqrt(5.0), 0, HFC_NN_GAIN_LEAKY_RELU, 1,
                              hfc_nn_stream_of("fc2.weight"));
  hfc_nn_fill_uniform(m.b1, HID, -1 / sqrt(IN), 1 / sqrt(IN), 1, hfc_nn_stream_of("fc1.bias"));
  hfc_nn_fill_uniform(m.b2, OUT, -1 / sqrt(HID), 1 / sqrt(HID), 1, hfc_nn_stream_of("fc2.bias"));
  if (rank != 0) memset(m.w1, 0, sizeof m.w1); /* prove that the broadcast happens */
  hfc_nn_optim_param prm[4] = {
      hfc_nn_optim_param_make("fc1.weight", m.w1, m.g1, HID * IN), hfc_nn_optim_param_make("fc1.bias", m.b1, m.gb1, HID),
      hfc_nn_optim_param_make("fc2.weight", m.w2, m.g2, OUT * HID), hfc_nn_optim_param_make("fc2.bias", m.b2, m.gb2, OUT)};
  prm[0].n_dims = prm[2].n_dims = 2;
  prm[0].shape[0] = HID;
  prm[0].shape[1] = IN;
  prm[2].shape[0] = OUT;
  prm[2].shape[1] = HID;
  hfc_nn_optim_opts o = hfc_nn_optim_defaults(HFC_NN_ADAM);
  o.lr = 0.01;
  if (hfc_nn_optim_create(&o, prm, 4, &opt) < 0 || hfc_nn_dist_broadcast_params(d, prm, 4) < 0) goto fail;
  int share = gb / size;
  double first = 0, last = 0;
  for (int s = 0; s < steps; s++) {
    memset(m.g1, 0, sizeof m.g1);
    memset(m.gb1, 0, sizeof m.gb1);
    memset(m.g2, 0, sizeof m.g2);
    memset(m.gb2, 0, sizeof m.gb2);
    double loss = 0;
    for (int j = rank * share; j < (rank + 1) * share; j++) {
      float x[IN], t[OUT];
      sample((uint64_t)s * (uint64_t)gb + (uint64_t)j, x, t);
      loss += backprop(&m, x, t, 1.0f / (float)gb);
    }
    loss /= gb;
    if (hfc_nn_dist_allreduce_grads(d, prm, 4, 1.0) < 0 || hfc_nn_dist_sum(d, &loss, 1) < 0 ||
        hfc_nn_optim_step(opt, o.lr) < 0)
      goto fail;
    if (s == 0) first = loss;
    last = loss;
  }
  if (rank == 0) {
    printf("%d process(es), %d steps, global batch %d: loss %.6f -> %.6f\n", size, steps, gb, first, last);
    if (hfc_nn_ckpt_save(argv[1], prm, 4, opt, NULL, 0) < 0) goto fail;
  }
  if (hfc_nn_dist_barrier(d) < 0) goto fail;
  rc = last < first ? 0 : 1;
  if (rc) fprintf(stderr, "mpi_dist_train: loss did not decrease\n");
  goto out;
fail:
  fprintf(stderr, "mpi_dist_train: rank %d: %s\n", rank, hfc_error_message());
out:
  hfc_nn_optim_free(opt);
  hfc_nn_dist_finalize(d);
  return rc;
}
