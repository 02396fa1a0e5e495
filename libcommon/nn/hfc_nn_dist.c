/* Data-parallel gradient reduction; the contract is in hfc_nn_dist.h. */
#include "nn/hfc_nn_dist.h"

#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

#ifdef HFC_HAVE_MPI
#include <mpi.h>

#define CHUNK ((size_t)1 << 20)

struct hfc_nn_dist {
  int rank, size;
  int we_initialised;
  float *send, *recv; /* [CHUNK], [size * CHUNK] */
  double *dsend, *drecv;
};

int hfc_nn_dist_available(void) { return 1; }

static int mpi_fail(int err, const char *what) {
  char msg[MPI_MAX_ERROR_STRING];
  int len = 0;
  if (MPI_Error_string(err, msg, &len) != MPI_SUCCESS) len = 0;
  msg[len] = 0;
  return hfc_error_set(HFC_EIO, "MPI: %s failed: %s", what, msg);
}

int hfc_nn_dist_init(int *argc, char ***argv, hfc_nn_dist **out) {
  *out = NULL;
  int inited = 0, err;
  MPI_Initialized(&inited);
  hfc_nn_dist *d = NULL;
  HFC_NEW_ZEROED(d, 1);
  if (!d) return HFC_ENOMEM;
  if (!inited) {
    if ((err = MPI_Init(argc, argv)) != MPI_SUCCESS) {
      free(d);
      return mpi_fail(err, "MPI_Init");
    }
    d->we_initialised = 1;
  }
  /* Errors come back as codes, so that we report them instead of MPI aborting the job. */
  MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
  MPI_Comm_rank(MPI_COMM_WORLD, &d->rank);
  MPI_Comm_size(MPI_COMM_WORLD, &d->size);
  d->send = hfc_malloc_array(CHUNK, sizeof(float));
  d->recv = hfc_malloc_array((size_t)d->size * CHUNK, sizeof(float));
  if (!d->send || !d->recv) {
    hfc_nn_dist_finalize(d);
    return HFC_ENOMEM;
  }
  *out = d;
  return 0;
}

void hfc_nn_dist_finalize(hfc_nn_dist *d) {
  if (!d) return;
  int fin = 0;
  MPI_Finalized(&fin);
  if (d->we_initialised && !fin) MPI_Finalize();
  free(d->send);
  free(d->recv);
  free(d->dsend);
  free(d->drecv);
  free(d);
}

int hfc_nn_dist_rank(const hfc_nn_dist *d) { return d->rank; }
int hfc_nn_dist_size(const hfc_nn_dist *d) { return d->size; }

static int check_sizes(hfc_nn_dist *d, const hfc_nn_optim_param *params, size_t n_params) {
  unsigned long long mine[2] = {n_params, 0}, lo[2], hi[2];
  for (size_t i = 0; i < n_params; i++) mine[1] += params[i].n;
  int err = MPI_Allreduce(mine, lo, 2, MPI_UNSIGNED_LONG_LONG, MPI_MIN, MPI_COMM_WORLD);
  if (err == MPI_SUCCESS) err = MPI_Allreduce(mine, hi, 2, MPI_UNSIGNED_LONG_LONG, MPI_MAX, MPI_COMM_WORLD);
  if (err != MPI_SUCCESS) return mpi_fail(err, "MPI_Allreduce");
  HFC_RETURN_ERROR_IF(lo[0] != hi[0] || lo[1] != hi[1], HFC_EMISMATCH,
                      "MPI: ranks hold different parameter lists (%llu..%llu tensors, %llu..%llu values)",
                      lo[0], hi[0], lo[1], hi[1]);
  return 0;
}

/* Walks the parameters as one flat array in chunks: fill send, exchange, scatter back. */
int hfc_nn_dist_allreduce_grads(hfc_nn_dist *d, const hfc_nn_optim_param *params, size_t n_params,
                                double scale) {
  HFC_FORWARD_IF_ERROR(check_sizes(d, params, n_params));
  size_t pi = 0, off = 0; /* read cursor */
  size_t wi = 0, woff = 0; /* write cursor */
  for (;;) {
    size_t k = 0;
    while (k < CHUNK && pi < n_params) {
      size_t take = params[pi].n - off;
      if (take > CHUNK - k) take = CHUNK - k;
      memcpy(d->send + k, params[pi].g + off, take * sizeof(float));
      k += take;
      off += take;
      if (off == params[pi].n) {
        pi++;
        off = 0;
      }
    }
    if (k == 0) break;
    int err = MPI_Allgather(d->send, (int)k, MPI_FLOAT, d->recv, (int)k, MPI_FLOAT, MPI_COMM_WORLD);
    if (err != MPI_SUCCESS) return mpi_fail(err, "MPI_Allgather");
    size_t j = 0;
    while (j < k) {
      while (woff == params[wi].n) {
        wi++;
        woff = 0;
      }
      size_t take = params[wi].n - woff;
      if (take > k - j) take = k - j;
      float *g = params[wi].g + woff;
      for (size_t t = 0; t < take; t++) {
        double s = 0;
        for (int r = 0; r < d->size; r++) s += (double)d->recv[(size_t)r * k + j + t];
        g[t] = (float)(scale * s);
      }
      j += take;
      woff += take;
    }
  }
  return 0;
}

int hfc_nn_dist_broadcast_params(hfc_nn_dist *d, const hfc_nn_optim_param *params, size_t n_params) {
  HFC_FORWARD_IF_ERROR(check_sizes(d, params, n_params));
  for (size_t i = 0; i < n_params; i++)
    for (size_t off = 0; off < params[i].n; off += CHUNK) {
      size_t k = params[i].n - off < CHUNK ? params[i].n - off : CHUNK;
      int err = MPI_Bcast(params[i].p + off, (int)k, MPI_FLOAT, 0, MPI_COMM_WORLD);
      if (err != MPI_SUCCESS) return mpi_fail(err, "MPI_Bcast");
    }
  return 0;
}

int hfc_nn_dist_sum(hfc_nn_dist *d, double *vals, size_t n) {
  HFC_RETURN_ERROR_IF(n > CHUNK, HFC_EINVAL, "MPI: hfc_nn_dist_sum takes at most %zu values", CHUNK);
  double *all = hfc_malloc_array((size_t)d->size * (n ? n : 1), sizeof(double));
  if (!all) return HFC_ENOMEM;
  int err = MPI_Allgather(vals, (int)n, MPI_DOUBLE, all, (int)n, MPI_DOUBLE, MPI_COMM_WORLD);
  if (err != MPI_SUCCESS) {
    free(all);
    return mpi_fail(err, "MPI_Allgather");
  }
  for (size_t i = 0; i < n; i++) {
    double s = 0;
    for (int r = 0; r < d->size; r++) s += all[(size_t)r * n + i];
    vals[i] = s;
  }
  free(all);
  return 0;
}

int hfc_nn_dist_barrier(hfc_nn_dist *d) {
  (void)d;
  int err = MPI_Barrier(MPI_COMM_WORLD);
  return err == MPI_SUCCESS ? 0 : mpi_fail(err, "MPI_Barrier");
}

#else /* no MPI in this build */

struct hfc_nn_dist {
  int unused;
};

#define NO_MPI() \
  hfc_error_set(HFC_EUNSUPPORTED, "MPI: this build has no MPI (install libopenmpi-dev and reconfigure)")

int hfc_nn_dist_available(void) { return 0; }
int hfc_nn_dist_init(int *argc, char ***argv, hfc_nn_dist **out) {
  (void)argc;
  (void)argv;
  *out = NULL;
  return NO_MPI();
}
void hfc_nn_dist_finalize(hfc_nn_dist *d) { free(d); }
int hfc_nn_dist_rank(const hfc_nn_dist *d) { return 0; }
int hfc_nn_dist_size(const hfc_nn_dist *d) { return 1; }
int hfc_nn_dist_allreduce_grads(hfc_nn_dist *d, const hfc_nn_optim_param *params, size_t n_params,
                                double scale) {
  return NO_MPI();
}
int hfc_nn_dist_broadcast_params(hfc_nn_dist *d, const hfc_nn_optim_param *params, size_t n_params) {
  return NO_MPI();
}
int hfc_nn_dist_sum(hfc_nn_dist *d, double *vals, size_t n) { return NO_MPI(); }
int hfc_nn_dist_barrier(hfc_nn_dist *d) { return NO_MPI(); }

#endif
